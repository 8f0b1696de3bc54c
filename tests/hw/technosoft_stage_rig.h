#pragma once
/// @file
/// Test fixture base for TechnosoftStage end to end: three simulated drives on
/// an in-process bus, a monitor that records every frame, and the stage as
/// the master. Shared by the stage and supervision tests.

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "atc/hw/inprocess_can_bus.h"
#include "atc/hw/simulated_ds402_node.h"
#include "atc/hw/technosoft_stage.h"

#include "hw/fake_responder.h"

namespace atc::hw::testing {

/// The axes' start positions (mm) of the rig's drives.
inline const Eigen::Vector3d kRigStart(1.0, -2.0, 3.5);

class TechnosoftStageRig : public ::testing::Test {
 protected:
  /// Adjusts the options of drive `axis` (0..2) before it starts.
  using AdjustNode = std::function<void(int axis, SimulatedDs402NodeOptions* o)>;

  /// Stage options of the rig: 20 ms heartbeats, timeouts generous against
  /// scheduling stalls of a loaded CI machine.
  static TechnosoftStageOptions Options() {
    TechnosoftStageOptions o;
    o.heartbeat_period_s = 0.02;
    o.heartbeat_timeout_s = 0.5;
    o.drive_heartbeat_timeout_s = 0.5;  // The drives' supervision of the master, as generous.
    o.boot_timeout_s = 1.0;
    o.master.sdo_timeout_s = 0.1;
    return o;
  }

  /// (Re)builds bus, drives, monitor and stage; the drives start at kRigStart
  /// with the stage's node ids and scaling, each adjusted by `adjust`.
  void BuildRig(const TechnosoftStageOptions& options, const AdjustNode& adjust) {
    stage_.reset();
    nodes_.clear();
    monitor_.reset();
    bus_ = std::make_unique<InProcessCanBus>();
    for (int i = 0; i < 3; ++i) {
      const auto k = static_cast<std::size_t>(i);
      SimulatedDs402NodeOptions n = SimulatedDs402NodeOptions::ForAxis(
          options.node_ids[k], options.scaling[k], {0.002, 877.5, 2.0e4}, kRigStart[i]);
      adjust(i, &n);
      nodes_.push_back(std::make_unique<SimulatedDs402Node>(
          bus_->CreateEndpoint("node" + std::to_string(i)), n));
      nodes_.back()->Start();
    }
    monitor_ = std::make_unique<FakeResponder>(bus_->CreateEndpoint("monitor"), nullptr);
    stage_ = std::make_unique<TechnosoftStage>(bus_->CreateEndpoint("master"), options);
  }

  void ConfigureAndActivate() {
    ASSERT_NO_THROW(stage_->Configure());
    ASSERT_NO_THROW(stage_->Activate());
  }

  /// One pipeline cycle: Read (its SYNC applies the previous Write; waiting up
  /// to 50 ms for the answers to the previous SYNC), then Write.
  pipeline::HwStatus Cycle(const Eigen::Vector3d& setpoint, double rpm = 0.0,
                           pipeline::JointState* out = nullptr,
                           pipeline::HwStatus* write_status = nullptr) {
    using pipeline::HwStatus;
    pipeline::JointState s;
    HwStatus r = HwStatus::kNoData;
    for (int i = 0; i < 500; ++i) {
      r = stage_->Read(t_, &s);
      if (r != HwStatus::kNoData) break;
      stage_->master().transport().WaitReadable(0.0001);
    }
    // A faulted stage answers at once; keep the pace of a 1 kHz loop so the
    // drives see the frames at a realistic rate.
    if (r == HwStatus::kError) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    t_ += 0.001;
    const HwStatus w = stage_->Write(t_, setpoint, rpm);
    if (write_status != nullptr) *write_status = w;
    if (out != nullptr) *out = s;
    return r;
  }

  using NodePredicate = std::function<bool(const SimulatedNodeSnapshot&)>;

  /// Waits (bounded, about `max_ms` ms) until node `i` satisfies `pred`.
  bool WaitForNode(std::size_t i, const NodePredicate& pred, int max_ms = 1000) {
    for (int k = 0; k < max_ms; ++k) {
      if (pred(nodes_[i]->snapshot())) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return pred(nodes_[i]->snapshot());
  }

  std::unique_ptr<InProcessCanBus> bus_;
  std::vector<std::unique_ptr<SimulatedDs402Node>> nodes_;
  std::unique_ptr<FakeResponder> monitor_;
  std::unique_ptr<TechnosoftStage> stage_;
  double t_{0.0};
};

}  // namespace atc::hw::testing
