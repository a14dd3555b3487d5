// Built when tools/listen/source_shm.cpp is absent from the tree.
#include "tools/listen/pose_source.hpp"

namespace headtrack {

Result<std::unique_ptr<PoseSource>> open_shm_source(const std::string& name) {
  return make_error("--shm " + name + ": headtrack-listen was built without shm support");
}

}  // namespace headtrack
