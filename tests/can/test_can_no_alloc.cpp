// The CAN frame path allocates nothing: encoding every message and writing 1000 frames to a candump
// log, the in-memory bus, and reading the log back, all with the malloc/new counter armed.
#include <gtest/gtest.h>

// alloc_counter.h replaces malloc, which breaks AddressSanitizer's own allocator: sanitizer builds
// skip these tests (ASan has its own leak and heap checks there).
// clang 14 does not define __SANITIZE_ADDRESS__ under ASan; __has_feature says so.
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define __SANITIZE_ADDRESS__ 1
#endif
#endif
#if !defined(__SANITIZE_ADDRESS__)
#include "alloc_counter.h"  // the one translation unit of test_can that includes it
#define DUB4_COUNTS_ALLOCATIONS 1
#endif
#include "can_test_util.h"
#include "firmware/can/dub4_messages.h"
#include "hal/can/candump_reader.h"
#include "hal/can/candump_writer.h"
#include "hal/can/memory_bus.h"

using namespace dub4;
using std::chrono::microseconds;

#if DUB4_COUNTS_ALLOCATIONS

TEST(CanNoAlloc, EncodeAndWrite1000FramesWithoutHeap) {
  test::CanTempDir tmp;
  const std::string path = tmp.file("noalloc.log");
  hal::CandumpWriter writer;
  ASSERT_TRUE(writer.open(path));
  hal::MemoryCanBus memory(16);

  int frames = 0, errors = 0;
  long allocations = 0;
  {
    test::AllocationScope scope;
    std::uint8_t counter = 0;
    for (int cycle = 0; frames < 1000; ++cycle) {
      can::PoseMessage pose;
      pose.x_m = 0.01 * cycle;
      pose.y_m = -0.02 * cycle;
      pose.z_m = 0.001 * cycle;
      pose.yaw_rad = 0.001 * cycle;
      pose.node_id = std::uint32_t(cycle / 30);
      pose.map_revision = 3;
      hal::CanFrame out[can::kPoseFrames + 3];
      int n = 0;
      errors += !can::encode_pose(pose, counter, out, n);
      errors += !can::encode_velocity({1.0, 0.0, 0.01}, counter, out[n++]);
      errors += !can::encode_accuracy({0.05, 0.05, 0.1, 0.002}, counter, out[n++]);
      can::StatusMessage status;
      status.state = can::PodState::tracking;
      status.inlier_count = 150 + cycle % 50;
      errors += !can::encode_status(status, counter, out[n++]);
      for (int i = 0; i < n && frames < 1000; ++i, ++frames) {
        errors += writer.send(out[i]) != hal::CanError::ok;
        errors += memory.send(out[i]) != hal::CanError::ok;
        hal::CanFrame back;
        errors += memory.receive(back, microseconds(0)) != hal::CanError::ok;
      }
      counter = can::next_counter(counter);
    }
    errors += writer.flush() != hal::CanError::ok;
    allocations = scope.count();
  }
  EXPECT_EQ(errors, 0);
  EXPECT_EQ(frames, 1000);
  EXPECT_EQ(allocations, 0) << "heap allocations while encoding and writing";
  ASSERT_EQ(writer.close(), hal::CanError::ok) << writer.last_error();

  hal::CandumpReader reader;
  ASSERT_TRUE(reader.open(path));
  int read = 0;
  {
    test::AllocationScope scope;
    hal::CanFrame f;
    while (reader.receive(f, microseconds(0)) == hal::CanError::ok) ++read;
    allocations = scope.count();
  }
  EXPECT_EQ(read, 1000);
  EXPECT_EQ(allocations, 0) << "heap allocations while reading the log";
}

TEST(CanNoAlloc, CounterSeesAllocations) {
  // Guards the guard: the counter must notice an allocation, or the test above proves nothing.
  long allocations = 0;
  {
    test::AllocationScope scope;
    void* volatile p = std::malloc(64);  // volatile: the call cannot be optimised away
    std::free(p);
    allocations = scope.count();
  }
  EXPECT_GE(allocations, 1);
}

#else

TEST(CanNoAlloc, EncodeAndWrite1000FramesWithoutHeap) {
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer (alloc_counter.h replaces malloc)";
}

#endif
