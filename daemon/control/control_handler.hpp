// ControlHandler: what the daemon implements to answer control commands.
#pragma once

#include <filesystem>
#include <optional>

#include <nlohmann/json.hpp>

#include "pipeline/core/result.hpp"

namespace headtrack::daemon {

// Called on the control server's thread, one call at a time, never concurrently with itself;
// the implementation must be thread-safe with respect to the pipeline threads. Calls should
// return within a few hundred ms (hand long work to the pipeline and report "started"): while
// one runs, the other control clients wait. Returned objects are merged into the reply
// {"ok":true, ...}; a non-object value is sent as {"ok":true,"result":value}. An Error becomes
// {"ok":false,"error":message}; an exception becomes {"ok":false,"error":"internal error: ..."}.
class ControlHandler {
 public:
  virtual ~ControlHandler() = default;
  virtual nlohmann::json status() = 0;  // fields: daemon/ctl/README.md
  virtual nlohmann::json stats() = 0;
  virtual Result<nlohmann::json> reset_reference() = 0;
  virtual Result<nlohmann::json> db_save(const std::filesystem::path& file) = 0;
  virtual Result<nlohmann::json> db_load(const std::filesystem::path& file) = 0;
  // dir absent: the daemon's configured recording directory.
  virtual Result<nlohmann::json> record_start(const std::optional<std::filesystem::path>& dir) = 0;
  virtual Result<nlohmann::json> record_stop() = 0;
};

}  // namespace headtrack::daemon
