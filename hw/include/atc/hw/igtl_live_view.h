#pragma once
/// @file
/// A live view of a running device for 3D Slicer (SlicerOpenIGTLink's
/// OpenIGTLinkIF module as a client, docs/slicer.md): `atc run --slicer-port`
/// serves OpenIGTLink on TCP and sends each connected client
///   - the constraint meshes once, as POLYDATA (device "<mesh_device>", or
///     "<mesh_device>_<k>" for several);
///   - at `rate_hz`, TRANSFORM messages of the home and the target position
///     (translation only, in the constraint frame K, millimetres), a STRING
///     with mode, rpm, controller status and safe-state cause, and a STATUS
///     (OK while operating; DISABLED with the cause's name in the safe state).
/// Everything is in K, the plan's frame, so Slicer shows the burr against the
/// constraints without a registration of its own.
///
/// The real-time loop only calls Publish() (a lock-free store of the newest
/// tick); a thread of its own accepts clients and writes with non-blocking
/// sockets, so a slow or vanished viewer never delays a tick: a client whose
/// unsent data exceeds a bound is disconnected instead.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "atc/geometry/triangle_mesh.h"
#include "atc/hw/tracking/latest_value.h"
#include "atc/pipeline/telemetry.h"

namespace atc::hw {

struct LiveViewOptions {
  /// TCP port (OpenIGTLink's registered port is 18944); 0 picks a free port.
  int port{18944};
  /// Address to listen on: loopback by default, "0.0.0.0" for a Slicer on
  /// another machine of the operating-room network.
  std::string bind_address{"127.0.0.1"};
  /// Updates per second (Slicer redraws at up to about 60 Hz).
  double rate_hz{30.0};
  std::string home_device{"ATC_Home"};
  std::string target_device{"ATC_Target"};
  std::string text_device{"ATC_State"};
  std::string status_device{"ATC_Status"};
  std::string mesh_device{"ATC_Constraint"};
  /// Unsent bytes per client beyond which the client is dropped.
  std::size_t max_pending_bytes{std::size_t{4} << 20};

  /// @throws atc::Error naming the field (port range, rate, device names of
  ///         at most 20 characters as OpenIGTLink allows).
  void Validate() const;
  std::string Summary() const;
};

class IgtlLiveView {
 public:
  /// Listens and starts the sending thread.
  /// @throws atc::Error naming the address and port when the socket cannot be
  ///         opened or bound, or when options are invalid.
  IgtlLiveView(const LiveViewOptions& options, std::vector<geometry::TriangleMesh> meshes);
  ~IgtlLiveView();
  IgtlLiveView(const IgtlLiveView&) = delete;
  IgtlLiveView& operator=(const IgtlLiveView&) = delete;

  /// Real-time side: noexcept, allocation-free, never blocks.
  void Publish(const pipeline::TelemetryRecord& record) noexcept { latest_.Store(record); }

  /// The port listened on (the chosen one when options.port was 0).
  int port() const { return port_; }
  std::size_t clients() const { return clients_.load(); }
  std::size_t updates_sent() const { return updates_sent_.load(); }
  std::size_t clients_dropped() const { return clients_dropped_.load(); }
  std::string Describe() const;

 private:
  struct Client;
  void Serve();
  void Accept(std::vector<Client>* clients);
  std::vector<std::uint8_t> UpdateMessages(const pipeline::TelemetryRecord& r) const;

  LiveViewOptions options_;
  std::vector<std::uint8_t> mesh_messages_;
  int listen_fd_{-1};
  int port_{0};
  LatestValue<pipeline::TelemetryRecord> latest_;
  std::atomic<bool> stop_{false};
  std::atomic<std::size_t> clients_{0};
  std::atomic<std::size_t> updates_sent_{0};
  std::atomic<std::size_t> clients_dropped_{0};
  std::thread thread_;
};

}  // namespace atc::hw
