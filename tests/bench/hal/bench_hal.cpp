// Timings of the hal/ hot paths: per-message encode and decode, the LinkReceiver, the CRC, and a
// virtual-bus send/receive. Figures and the command are in docs/hal.md.
#include <benchmark/benchmark.h>

#include "auv/hal/virtual_bus.hpp"
#include "auv/protocol/codec.hpp"
#include "auv/protocol/crc8.hpp"
#include "auv/protocol/link_receiver.hpp"

namespace {
using namespace auv::hal;
using namespace auv::proto;

template <typename M>
M sample();
template <>
Sync sample() {
  return {1234, 61700};
}
template <>
Command sample() {
  return {CommandCode::kSelectController, 2, 0};
}
template <>
ThrusterSetpoints sample() {
  return {0, true, {12.5, -40.0, 300.0}};
}
template <>
Ahrs sample() {
  return {true, 1234, 1.2345, -0.02};
}
template <>
PressureDepth sample() {
  return {true, 1234, 12.345};
}
template <>
DvlVelocity sample() {
  return {true, 1234, 0.51, -0.12, 0.05};
}
template <>
PositionFix sample() {
  return {true, 1234, 12.34, -56.78};
}
template <>
ThrusterTelemetry sample() {
  return {3, true, 42.5, 3.2, 0};
}
template <>
ControllerStatus sample() {
  return {VehicleMode::kTracking, 2, 1, 5000, 220};
}
template <>
ControllerSigma sample() {
  return {{0.01, -0.02, 0.003, 0.0004}};
}
template <>
ControllerError sample() {
  return {{0.05, -0.01, 0.2, 0.01}};
}
template <>
ControllerFaults sample() {
  return {0, 1, 2, 3, 0, 0};
}
template <>
Heartbeat sample() {
  return {0, NodeState::kOperational, 3600, Health::kOk, 0, 0};
}

template <typename M>
void BM_Encode(benchmark::State& state) {
  M msg = sample<M>();
  std::uint8_t counter = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(msg);
    const Encoded e = encode(msg, counter++);
    benchmark::DoNotOptimize(e);
  }
}

template <typename M>
void BM_Decode(benchmark::State& state) {
  CanFrame frame = encode(sample<M>(), 1).frame;
  for (auto _ : state) {
    benchmark::DoNotOptimize(frame);
    const DecodeResult<M> d = decode<M>(frame);
    benchmark::DoNotOptimize(d);
  }
}

#define AUV_BENCH_MESSAGE(M)                            \
  BENCHMARK_TEMPLATE(BM_Encode, M)->Name("encode/" #M); \
  BENCHMARK_TEMPLATE(BM_Decode, M)->Name("decode/" #M)

AUV_BENCH_MESSAGE(Sync);
AUV_BENCH_MESSAGE(Command);
AUV_BENCH_MESSAGE(ThrusterSetpoints);
AUV_BENCH_MESSAGE(Ahrs);
AUV_BENCH_MESSAGE(PressureDepth);
AUV_BENCH_MESSAGE(DvlVelocity);
AUV_BENCH_MESSAGE(PositionFix);
AUV_BENCH_MESSAGE(ThrusterTelemetry);
AUV_BENCH_MESSAGE(ControllerStatus);
AUV_BENCH_MESSAGE(ControllerSigma);
AUV_BENCH_MESSAGE(ControllerError);
AUV_BENCH_MESSAGE(ControllerFaults);
AUV_BENCH_MESSAGE(Heartbeat);

// LinkReceiver::accept on an in-sequence stream of one ID (decode + counter check + variant).
void BM_LinkReceiverAccept(benchmark::State& state) {
  std::array<CanFrame, 16> frames{};
  for (std::uint8_t c = 0; c < 16; ++c) {
    frames[c] = encode(sample<DvlVelocity>(), c).frame;
  }
  LinkReceiver rx;
  std::size_t i = 0;
  for (auto _ : state) {
    const AnyDecoded d = rx.accept(frames[i++ & 15U]);
    benchmark::DoNotOptimize(d);
  }
  if (rx.rejected_total() != 0) {
    state.SkipWithError("unexpected rejections");
  }
}
BENCHMARK(BM_LinkReceiverAccept)->Name("link_receiver/accept_dvl");

void BM_Crc8(benchmark::State& state) {
  std::array<std::uint8_t, 9> bytes{1, 2, 3, 4, 5, 6, 7, 8, 9};
  for (auto _ : state) {
    benchmark::DoNotOptimize(bytes);
    benchmark::DoNotOptimize(crc8_j1850(bytes));
  }
}
BENCHMARK(BM_Crc8)->Name("crc8_j1850/9_bytes");

// One frame sent by one node and received by each of the others (auto-delivery).
void BM_VirtualBusSendReceive(benchmark::State& state) {
  const auto nodes = static_cast<std::size_t>(state.range(0));
  VirtualBus bus(VirtualBusConfig{nodes, 64, 256, true});
  std::vector<VirtualBusNode*> n;
  n.reserve(nodes);
  for (std::size_t i = 0; i < nodes; ++i) {
    n.push_back(bus.attach());
  }
  const CanFrame f = encode(sample<Ahrs>(), 0).frame;
  RxFrame rx;
  for (auto _ : state) {
    n[0]->send(f);
    for (std::size_t i = 1; i < nodes; ++i) {
      n[i]->receive(rx);
    }
    benchmark::DoNotOptimize(rx);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_VirtualBusSendReceive)->Name("virtual_bus/send_receive")->Arg(2)->Arg(4);

// Queued mode: 16 frames from two nodes, arbitrated by deliver(), read by a third.
void BM_VirtualBusArbitrated(benchmark::State& state) {
  VirtualBus bus(VirtualBusConfig{3, 64, 256, false});
  VirtualBusNode* a = bus.attach();
  VirtualBusNode* b = bus.attach();
  VirtualBusNode* c = bus.attach();
  RxFrame rx;
  for (auto _ : state) {
    for (std::uint32_t i = 0; i < 8; ++i) {
      CanFrame f{};
      f.id = 0x200 + i;
      f.len = 8;
      a->send(f);
      f.id = 0x100 + i;
      b->send(f);
    }
    bus.deliver();
    while (c->receive(rx)) {
      benchmark::DoNotOptimize(rx);
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 16);
}
BENCHMARK(BM_VirtualBusArbitrated)->Name("virtual_bus/arbitrate_16_frames");

}  // namespace

BENCHMARK_MAIN();
