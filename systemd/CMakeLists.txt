# systemd integration of headtrackd: unit, udev rules, sysctl, tmpfiles, sysusers, config.
include(GNUInstallDirs)

# Debian 12 (merged /usr) paths, relative to CMAKE_INSTALL_PREFIX (/usr for packages).
set(HEADTRACK_SYSTEMD_UNITDIR "lib/systemd/system" CACHE STRING "systemd system unit directory")
set(HEADTRACK_UDEV_RULESDIR "lib/udev/rules.d" CACHE STRING "udev rules directory")
set(HEADTRACK_SYSCTLDIR "lib/sysctl.d" CACHE STRING "sysctl.d directory")
set(HEADTRACK_TMPFILESDIR "lib/tmpfiles.d" CACHE STRING "tmpfiles.d directory")
set(HEADTRACK_SYSUSERSDIR "lib/sysusers.d" CACHE STRING "sysusers.d directory")

# The installed unit runs the installed daemon.
set(HEADTRACKD_PATH "${CMAKE_INSTALL_FULL_BINDIR}/headtrackd")
configure_file(headtrackd.service.in ${CMAKE_CURRENT_BINARY_DIR}/headtrackd.service @ONLY)

# tests/systemd verifies a copy of this unit whose ExecStart= points at the built headtrackd.
set_property(GLOBAL PROPERTY HEADTRACK_UNIT_FILE ${CMAKE_CURRENT_BINARY_DIR}/headtrackd.service)

install(FILES ${CMAKE_CURRENT_BINARY_DIR}/headtrackd.service DESTINATION ${HEADTRACK_SYSTEMD_UNITDIR})
install(FILES 60-headtrack.rules DESTINATION ${HEADTRACK_UDEV_RULESDIR})
install(FILES 60-headtrack.conf DESTINATION ${HEADTRACK_SYSCTLDIR})
install(FILES headtrack.tmpfiles DESTINATION ${HEADTRACK_TMPFILESDIR} RENAME headtrack.conf)
install(FILES headtrack.sysusers DESTINATION ${HEADTRACK_SYSUSERSDIR} RENAME headtrack.conf)
# Absolute: GNUInstallDirs maps prefix /usr to /etc here (a relative "etc" would give /usr/etc).
install(FILES ${PROJECT_SOURCE_DIR}/config/headtrackd.yaml
        DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/headtrack)
