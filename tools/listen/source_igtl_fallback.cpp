// Built when tools/listen/source_igtl.cpp is absent from the tree.
#include "tools/listen/pose_source.hpp"

namespace headtrack {

Result<std::unique_ptr<PoseSource>> open_igtl_source(const std::string& host_port) {
  return make_error("--igtl " + host_port + ": headtrack-listen was built without OpenIGTLink support");
}

}  // namespace headtrack
