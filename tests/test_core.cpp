// lib/core: math, spans, errors, parsers, progress, parallel-for.
#include <atomic>
#include <cstdio>
#include <vector>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "core/math.h"
#include "core/parallel.h"
#include "core/parse.h"
#include "core/progress.h"
#include "core/span.h"

using namespace hv;

TEST_CASE("vector math", "[core]") {
  const Vec3f a{1, 2, 3}, b{4, 5, 6};
  CHECK(dot(a, b) == 32.0f);
  CHECK(cross(Vec3f{1, 0, 0}, Vec3f{0, 1, 0}) == Vec3f{0, 0, 1});
  CHECK(length(Vec3f{3, 4, 0}) == Approx(5.0f));
  CHECK(length(normalize(Vec3f{0, 0, 7})) == Approx(1.0f));
  CHECK(normalize(Vec3f{}) == Vec3f{});
  CHECK(a[2] == 3.0f);
  CHECK(vmin(a, Vec3f{0, 9, 3}) == Vec3f{0, 2, 3});
}

TEST_CASE("box and ray clipping", "[core]") {
  Box3f box;
  CHECK(box.empty());
  box.extend(Vec3f{0, 0, 0});
  box.extend(Vec3f{1, 2, 3});
  CHECK_FALSE(box.empty());
  CHECK(box.contains(Vec3f{0.5f, 1, 1}));
  CHECK_FALSE(box.contains(Vec3f{1.5f, 1, 1}));

  Ray ray{{-1, 0.5f, 0.5f}, {1, 0, 0}};
  float t0 = 0, t1 = 1e30f;
  REQUIRE(clip_ray_to_box(ray, box, t0, t1));
  CHECK(t0 == Approx(1.0f));
  CHECK(t1 == Approx(2.0f));
  Ray miss{{-1, 5, 0.5f}, {1, 0, 0}};
  t0 = 0, t1 = 1e30f;
  CHECK_FALSE(clip_ray_to_box(miss, box, t0, t1));
  // A ray parallel to a slab, inside it, still hits.
  Ray parallel{{0.5f, -1, 0.5f}, {0, 1, 0}};
  t0 = 0, t1 = 1e30f;
  CHECK(clip_ray_to_box(parallel, box, t0, t1));
  CHECK(t0 == Approx(1.0f));
  CHECK(t1 == Approx(3.0f));
}

TEST_CASE("span views a vector", "[core]") {
  std::vector<int> values{1, 2, 3};
  Span<int> s = make_span(values);
  Span<const int> cs = s;
  CHECK(cs.size() == 3);
  CHECK(cs[1] == 2);
  CHECK(s.size_bytes() == 12);
  int sum = 0;
  for (int v : cs) sum += v;
  CHECK(sum == 6);
}

TEST_CASE("errors carry exit codes", "[core]") {
  try {
    fail(ExitCode::corrupt_store, "chunk {} damaged", 7);
    FAIL("fail() returned");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::corrupt_store);
    CHECK(std::string(e.what()) == "chunk 7 damaged");
  }
  CHECK(static_cast<int>(ExitCode::usage) == 2);
  CHECK(static_cast<int>(ExitCode::invalid_input) == 3);
  CHECK(static_cast<int>(ExitCode::partial) == 5);
  try {
    HV_CHECK(1 + 1 == 3);
    FAIL("HV_CHECK passed a false expression");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::runtime);
    CHECK(std::string(e.what()).find("1 + 1 == 3") != std::string::npos);
  }
}

TEST_CASE("index lists", "[core][parse]") {
  CHECK(parse_index_list("5") == std::vector<int64_t>{5});
  CHECK(parse_index_list("0-6:2") == std::vector<int64_t>{0, 2, 4, 6});
  CHECK(parse_index_list("0-263:2").size() == 132);
  CHECK(parse_index_list("1,4, 9") == std::vector<int64_t>{1, 4, 9});
  CHECK(parse_index_list("0-3,2-5") == std::vector<int64_t>{0, 1, 2, 3, 4, 5});
  CHECK(parse_index_list("0-7:3") == std::vector<int64_t>{0, 3, 6});
  for (const char* bad : {"", "a", "5-2", "1-", "-3", "1,,2", "0-10:0", "0-10:x", "4:2", "1.5"}) {
    INFO(bad);
    try {
      parse_index_list(bad);
      FAIL("accepted");
    } catch (const Error& e) {
      CHECK(e.code() == ExitCode::usage);
    }
  }
}

TEST_CASE("image sizes", "[core][parse]") {
  const ImageSize s = parse_image_size("1024x768");
  CHECK(s.width == 1024);
  CHECK(s.height == 768);
  CHECK(parse_image_size("64X64").width == 64);
  for (const char* bad : {"1024", "x10", "10x", "0x10", "10x-1", "axb", "100000x10"}) {
    INFO(bad);
    CHECK_THROWS_AS(parse_image_size(bad), Error);
  }
}

TEST_CASE("byte sizes", "[core][parse]") {
  CHECK(parse_byte_size("8GiB") == 8ull << 30);
  CHECK(parse_byte_size("512MiB") == 512ull << 20);
  CHECK(parse_byte_size("1.5G") == 1500000000ull);
  CHECK(parse_byte_size("4096") == 4096ull);
  CHECK(parse_byte_size("2 kib") == 2048ull);
  for (const char* bad : {"", "GiB", "8 parsecs", "-1G", "1e999"}) {
    INFO(bad);
    CHECK_THROWS_AS(parse_byte_size(bad), Error);
  }
  CHECK(format_bytes(1536) == "1.50 KiB");
  CHECK(format_bytes(12) == "12 B");
}

TEST_CASE("progress lines", "[core][progress]") {
  const std::string plain = Progress::format_line("steps", 5, 10, 10.0, false, false);
  CHECK(plain.find("steps: 5/10 (50%)") != std::string::npos);
  CHECK(plain.find("0.50/s") != std::string::npos);
  CHECK(plain.find("eta 00:10") != std::string::npos);
  const std::string bar = Progress::format_line("steps", 5, 10, 10.0, true, false);
  CHECK(bar.find("[###############---------------]") != std::string::npos);
  CHECK(bar.find("\x1b[") == std::string::npos);
  const std::string colored = Progress::format_line("steps", 5, 10, 10.0, true, true);
  CHECK(colored.find("\x1b[32m") != std::string::npos);

  // Not a terminal: plain lines, and a final one on finish().
  std::FILE* file = std::tmpfile();
  REQUIRE(file != nullptr);
  {
    Progress progress("frames", 3, ProgressMode::automatic, file);
    CHECK_FALSE(progress.uses_bar());
    progress.advance(3);
  }
  std::rewind(file);
  char buffer[256] = {};
  REQUIRE(std::fgets(buffer, sizeof buffer, file) != nullptr);
  CHECK(std::string(buffer).find("frames: 3/3 (100%)") != std::string::npos);
  std::fclose(file);

  std::FILE* never = std::tmpfile();
  {
    Progress progress("x", 2, ProgressMode::never, never);
    progress.advance(2);
  }
  CHECK(std::ftell(never) == 0);
  std::fclose(never);
  CHECK(parse_progress_mode("always") == ProgressMode::always);
  CHECK_THROWS_AS(parse_progress_mode("sometimes"), Error);
}

TEST_CASE("parallel_for visits each index once", "[core]") {
  std::vector<std::atomic<int>> hits(10000);
  parallel_for(0, 10000, [&](int64_t i) { hits[static_cast<size_t>(i)].fetch_add(1); });
  int wrong = 0;
  for (auto& h : hits) wrong += h.load() != 1;
  CHECK(wrong == 0);
  set_thread_count(1);
  CHECK(thread_count() == 1);
  set_thread_count(0);
}
