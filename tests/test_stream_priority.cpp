// The cache's priority rule and the packed step layout.
#include <cstdint>
#include <vector>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "store/host_step.h"
#include "stream/step_priority.h"
#include "test_stream_fakes.h"

using namespace hv;

namespace {

std::vector<int64_t> order_from(const StepPriority& priority, int64_t position) {
  std::vector<int64_t> steps;
  priority.for_each_in_order(position, [&](int64_t step) {
    steps.push_back(step);
    return true;
  });
  return steps;
}

}  // namespace

TEST_CASE("nearest step first and the later one of two equally near", "[stream][priority]") {
  const StepPriority priority = StepPriority::nearest_first(10);
  CHECK(order_from(priority, 5) == std::vector<int64_t>{5, 6, 4, 7, 3, 8, 2, 9, 1, 0});
  CHECK(order_from(priority, 0) == std::vector<int64_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9});
  CHECK(order_from(priority, 9) == std::vector<int64_t>{9, 8, 7, 6, 5, 4, 3, 2, 1, 0});
  // The urgency agrees with the order: strictly increasing along it.
  const auto order = order_from(priority, 4);
  for (size_t i = 1; i < order.size(); ++i) {
    CHECK(priority.urgency(order[i - 1], 4) < priority.urgency(order[i], 4));
  }
  CHECK(priority.urgency(5, 4) < priority.urgency(3, 4));  // forward wins the tie
  CHECK(priority.urgency(10, 4) == kNeverNeeded);          // outside the series
  // The visitor can stop the walk.
  std::vector<int64_t> first_three;
  priority.for_each_in_order(2, [&](int64_t step) {
    first_three.push_back(step);
    return first_three.size() < 3;
  });
  CHECK(first_three == std::vector<int64_t>{2, 3, 1});
}

TEST_CASE("with a schedule steps come in the order the frames need them", "[stream][priority]") {
  // A hold (step 1 twice), a jump back (step 0 again) and an unused step (6).
  const StepPriority priority = StepPriority::for_schedule({3, 1, 1, 4, 0, 5, 3, 2}, 7);
  CHECK(priority.frame_count() == 8);
  CHECK(order_from(priority, 0) == std::vector<int64_t>{3, 1, 4, 0, 5, 2});
  CHECK(order_from(priority, 4) == std::vector<int64_t>{0, 5, 3, 2});
  CHECK(priority.urgency(3, 0) == 0);
  CHECK(priority.urgency(3, 1) == 5);  // next used at frame 6
  CHECK(priority.urgency(1, 2) == 0);
  CHECK(priority.urgency(1, 3) == kNeverNeeded);
  CHECK(priority.urgency(6, 0) == kNeverNeeded);
  CHECK(priority.step_of_frame(3) == 4);
  // Frames already rendered are skipped: their steps are not fetched for them.
  const StepPriority skipping = StepPriority::for_schedule({kSkippedFrame, 2, kSkippedFrame, 0}, 3);
  CHECK(order_from(skipping, 0) == std::vector<int64_t>{2, 0});
  CHECK(skipping.urgency(1, 0) == kNeverNeeded);
  CHECK(skipping.urgency(0, 0) == 3);
  try {
    StepPriority::for_schedule({0, 1, 9}, 5);
    FAIL("a scheduled step outside the store was accepted");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::usage);
    CHECK(std::string(e.what()).find("frame 2 asks for step 9") != std::string::npos);
  }
}

TEST_CASE("a packed step is one aligned buffer with every array at its offset", "[stream]") {
  StepArrays host = test::make_fake_arrays(7, 10);
  host.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  host.tets = {{{0, 1, 2, 3}}};
  host.neighbors = {{{-1, -1, -1, -1}}};
  host.tet_block = {0};
  host.vertex_gradients = {{1, 2, 3}};
  host.kd_nodes = {{0.5f, KdNode::pack(KdNode::kLeaf, 3), 0}};
  host.domain = {{0, 0, 0}, {1, 1, 1}};
  host.block_count = 1;
  const HostStep packed = pack(host);
  CHECK(packed.bytes() == StepLayout::plan(counts_of(host.view())).bytes);
  CHECK(packed.bytes() >= host.bytes());
  CHECK(packed.bytes() % kPinnedAlignment == 0);
  CHECK(reinterpret_cast<uintptr_t>(packed.buffer().data()) % kPinnedAlignment == 0);
  for (const StepLayout::Array& array : packed.layout().arrays)
    CHECK(array.offset % kPinnedAlignment == 0);
  CHECK(packed.step_index == 7);
  CHECK(packed.field == "pressure");
  const StepView view = packed.view();
  REQUIRE(view.vertex_values.size() == 10);
  CHECK(view.vertex_values[9] == 7.0f);
  REQUIRE(view.vertices.size() == 4);
  CHECK(view.vertices[1].x == 1.0f);
  CHECK(view.tets[0].v[3] == 3);
  CHECK(view.neighbors[0].n[0] == -1);
  CHECK(view.vertex_gradients[0].z == 3.0f);
  CHECK(view.kd_nodes[0].patch_id() == 3);
  CHECK(view.patches.empty());
  CHECK(view.block_count == 1);
  CHECK(view.domain.hi.x == 1.0f);
  // Rebasing: a copy of the buffer elsewhere gives the same data at the same offsets.
  std::vector<std::byte> copy(packed.bytes());
  std::memcpy(copy.data(), packed.buffer().data(), packed.bytes());
  const StepView moved = packed.layout().view_at(copy.data());
  CHECK(reinterpret_cast<const std::byte*>(moved.vertex_values.data()) >= copy.data());
  CHECK(moved.vertex_values[0] == 7.0f);
  CHECK(moved.tets[0].v[1] == 1);
}
