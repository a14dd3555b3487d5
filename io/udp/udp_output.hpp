// Native UDP output (docs/protocol.md sections 1-2): one datagram per pose, and per event when
// enabled, to every configured unicast or multicast destination, without ever blocking.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "io/outputs/outputs_config.hpp"
#include "io/outputs/output_stats.hpp"
#include "io/outputs/published_pose.hpp"
#include "io/udp/endpoint.hpp"
#include "pipeline/core/result.hpp"

namespace headtrack {

class UdpPoseOutput final : public PoseOutput {
 public:
  // Errors name the key: "udp.destinations[1]: 'foo:99999': port out of range".
  static Result<std::unique_ptr<UdpPoseOutput>> create(const UdpOutputConfig& config);
  ~UdpPoseOutput() override;
  UdpPoseOutput(const UdpPoseOutput&) = delete;
  UdpPoseOutput& operator=(const UdpPoseOutput&) = delete;

  std::string name() const override { return "udp"; }
  void publish(const PublishedPose& pose) override;
  void publish_event(const TrackerEvent& event) override;
  // sent/dropped/errors count datagrams per destination; clients = number of destinations.
  OutputCounters counters() const override;

 private:
  UdpPoseOutput() = default;
  void send_to_all(const uint8_t* data, size_t size);

  int fd_ = -1;
  std::vector<udp::Endpoint> destinations_;
  bool events_ = true;
  OutputStats stats_;
};

Result<std::unique_ptr<PoseOutput>> make_udp_output(const UdpOutputConfig& config);

}  // namespace headtrack
