// The store: deltas, rigid motion, base + delta reproducing every step bit for bit, reading
// only what a scene needs, damage detection, and the rules for existing directories.
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <limits>

#include <catch2/catch.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/process_identity.h"
#include "store/chunk_io.h"
#include "store/store_reader.h"
#include "store/store_validate.h"
#include "store_fixture.h"

using namespace hv;
using hv::test::fixture_step;
using hv::test::TempDir;

namespace {

template <typename T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

void require_identical(const StepArrays& a, const StepArrays& b) {
  CHECK(a.step_index == b.step_index);
  CHECK(a.time == b.time);
  CHECK(a.field == b.field);
  CHECK(same_bytes(a.vertices, b.vertices));
  CHECK(same_bytes(a.tets, b.tets));
  CHECK(same_bytes(a.neighbors, b.neighbors));
  CHECK(same_bytes(a.tet_block, b.tet_block));
  CHECK(same_bytes(a.vertex_values, b.vertex_values));
  CHECK(same_bytes(a.vertex_gradients, b.vertex_gradients));
  CHECK(same_bytes(a.boundary, b.boundary));
  CHECK(same_bytes(a.patches, b.patches));
  CHECK(same_bytes(a.amr_values, b.amr_values));
  CHECK(same_bytes(a.kd_nodes, b.kd_nodes));
  CHECK(std::memcmp(&a.domain, &b.domain, sizeof a.domain) == 0);
  CHECK(a.value_min == b.value_min);
  CHECK(a.value_max == b.value_max);
  CHECK(a.block_count == b.block_count);
}

ExitCode code_of(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.code();
  }
  return ExitCode::ok;
}

std::string file_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void flip_byte(const std::string& path, uint64_t offset) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  REQUIRE(f);
  f.seekg(static_cast<std::streamoff>(offset));
  char c = 0;
  f.read(&c, 1);
  c = static_cast<char>(c ^ 0x5a);
  f.seekp(static_cast<std::streamoff>(offset));
  f.write(&c, 1);
}

}  // namespace

TEST_CASE("a rigid fit recovers a rotation and translation", "[store]") {
  const StepBlock block = hv::test::cube_block("b", 2, Vec3f(-1, -1, 0), 1.0f);
  const RigidTransform truth = hv::test::rotation_z(0.7, Vec3d(0.5, -2, 3));
  std::vector<Vec3d> moved;
  for (const Vec3f& p : apply_rigid(truth, block.positions)) moved.push_back(Vec3d(p));
  const RigidFit fit = fit_rigid(block.positions, moved);
  for (int i = 0; i < 9; ++i)
    CHECK(fit.transform.rotation[i] == Approx(truth.rotation[i]).margin(1e-6));
  for (int i = 0; i < 3; ++i) {
    CHECK(fit.transform.translation[i] == Approx(truth.translation[i]).margin(1e-5));
  }
  CHECK(fit.residual < rigid_tolerance(moved, 1e-6));

  // A deformed block is not rigid.
  moved[3].z += 0.05;
  CHECK(fit_rigid(block.positions, moved).residual > rigid_tolerance(moved, 1e-6));
}

TEST_CASE("block deltas are exact and pick the compact form", "[store]") {
  const StepProduct base = fixture_step(0);
  for (int s = 0; s < 4; ++s) {
    const StepProduct step = fixture_step(s);
    for (size_t b = 0; b < step.blocks.size(); ++b) {
      INFO("step " << s << " block " << step.blocks[b].name);
      const BlockDelta d = compute_block_delta(base.blocks[b], step.blocks[b]);
      StepBlock rebuilt;
      apply_block_delta(base.blocks[b], d, rebuilt, "test");
      CHECK(same_bytes(rebuilt.positions, step.blocks[b].positions));
      CHECK(same_bytes(rebuilt.tets, step.blocks[b].tets));
      CHECK(same_bytes(rebuilt.neighbors, step.blocks[b].neighbors));
      CHECK(same_bytes(rebuilt.boundary, step.blocks[b].boundary));
      CHECK(check_block(rebuilt, "test").empty());
      const std::string& name = step.blocks[b].name;
      if (s == 0) {
        CHECK(d.position_mode == PositionMode::same);
        CHECK(d.topology_mode == TopologyMode::delta);
        CHECK(d.removed_tets.empty());
        CHECK(d.added_tets.empty());
        CHECK(d.neighbor_changes.empty());
      } else if (name == "rotor") {
        CHECK(d.position_mode == PositionMode::rigid);  // stored as a transform
        CHECK(d.positions.empty());
      } else if (name == "stator") {
        CHECK(d.position_mode == PositionMode::same);
        CHECK(d.topology_mode == TopologyMode::delta);
        CHECK(d.removed_tets.size() == (s == 1 ? 6u : 18u));
        CHECK(d.added_tets.empty());
        // Blanking alone needs no neighbour changes: renumbering turns removed tets into -1.
        CHECK(d.neighbor_changes.empty());
        CHECK(!d.added_boundary.empty());
      } else if (name == "flap") {
        CHECK(d.position_mode == PositionMode::explicit_positions);
      } else if (name == "refined" && s >= 2) {
        CHECK(d.topology_mode == TopologyMode::full);
        CHECK(d.position_mode == PositionMode::explicit_positions);
      }
    }
  }
}

TEST_CASE("a delta with added tets records the changed neighbours", "[store]") {
  const StepBlock base = hv::test::cube_block("b", 2, Vec3f(0, 0, 0), 1.0f);
  StepBlock step = base;
  // Cell 0's tets move to the end: they become added tets, their neighbours changes.
  std::rotate(step.tets.begin(), step.tets.begin() + 6, step.tets.end());
  hv::test::connect_block(step);
  const BlockDelta d = compute_block_delta(base, step);
  CHECK(d.topology_mode == TopologyMode::delta);
  CHECK(d.removed_tets.size() == 6);
  CHECK(d.added_tets.size() == 6);
  CHECK(!d.neighbor_changes.empty());
  StepBlock rebuilt;
  apply_block_delta(base, d, rebuilt, "test");
  CHECK(same_bytes(rebuilt.tets, step.tets));
  CHECK(same_bytes(rebuilt.neighbors, step.neighbors));
  CHECK(same_bytes(rebuilt.boundary, step.boundary));

  // A damaged delta is refused, naming where.
  BlockDelta bad = d;
  bad.neighbor_changes[0].tet = 1000;
  CHECK_THROWS_WITH(apply_block_delta(base, bad, rebuilt, "f.chunk: topology"),
                    Catch::Contains("f.chunk: topology"));
  bad = d;
  bad.removed_tets = {5, 3};
  CHECK_THROWS_AS(apply_block_delta(base, bad, rebuilt, "f"), Error);
}

TEST_CASE("canonical order puts base tets first in base order", "[store]") {
  const StepBlock base = hv::test::cube_block("b", 2, Vec3f(0, 0, 0), 1.0f);
  std::vector<Tet> shuffled = base.tets;
  std::reverse(shuffled.begin(), shuffled.end());
  shuffled.erase(shuffled.begin() + 5);
  shuffled.push_back({{0, 1, 2, 26}});  // not in the base
  const CanonicalTetOrder canonical_order = canonical_tet_order(base.tets, shuffled);
  const std::vector<uint32_t>& order = canonical_order.order;
  REQUIRE(order.size() == shuffled.size());
  REQUIRE(canonical_order.base_of.size() == shuffled.size());
  CHECK(canonical_order.base_of.back() == -1);
  for (size_t i = 0; i + 1 < order.size(); ++i) {
    const int64_t b = canonical_order.base_of[i];
    REQUIRE(b >= 0);
    CHECK(std::memcmp(&base.tets[size_t(b)], &shuffled[order[i]], sizeof(Tet)) == 0);
  }
  std::vector<Tet> canonical;
  for (uint32_t i : order) canonical.push_back(shuffled[i]);
  CHECK(std::memcmp(&canonical.back(), &shuffled.back(), sizeof(Tet)) == 0);
  // Apart from the one removed tet, the others appear in base order.
  size_t at = 0;
  for (size_t i = 0; i + 1 < canonical.size(); ++i) {
    while (at < base.tets.size() && std::memcmp(&base.tets[at], &canonical[i], sizeof(Tet)) != 0) {
      ++at;
    }
    CHECK(at < base.tets.size());
  }
}

TEST_CASE("canonical order of a step in base order with cells gone and new ones between",
          "[store]") {
  const StepBlock base = hv::test::cube_block("b", 2, Vec3f(0, 0, 0), 1.0f);
  // The walk through the base matches the prefix up to the first new tet; the rest is sorted.
  std::vector<Tet> step;
  for (size_t i = 0; i < base.tets.size(); ++i) {
    if (i == base.tets.size() / 2) step.push_back({{0, 1, 2, 26}});  // new, in the middle
    if (i % 7 == 3) continue;                                        // gone
    step.push_back(base.tets[i]);
  }
  std::swap(step[step.size() - 1], step[step.size() - 2]);  // and two out of order
  const CanonicalTetOrder canonical = canonical_tet_order(base.tets, step);
  REQUIRE(canonical.order.size() == step.size());
  size_t matched = 0;
  int64_t last = -1;
  for (size_t i = 0; i < step.size(); ++i) {
    const int64_t b = canonical.base_of[i];
    const Tet& t = step[canonical.order[i]];
    if (b < 0) {
      CHECK(t.v[3] == 26);
      CHECK(i == step.size() - 1);  // the new tet last
      continue;
    }
    ++matched;
    CHECK(b > last);  // base order
    last = b;
    CHECK(std::memcmp(&base.tets[size_t(b)], &t, sizeof(Tet)) == 0);
  }
  CHECK(matched == step.size() - 1);
}

TEST_CASE("base + delta reproduces every step bit for bit", "[store]") {
  for (Codec codec : {Codec::none, Codec::zstd}) {
    INFO("codec " << int(codec));
    TempDir dir("store_roundtrip");
    hv::test::write_fixture_store(dir.str("run.hvs"), 4, codec);
    const StoreReader reader = StoreReader::open(dir.str("run.hvs"));
    REQUIRE(reader.step_count() == 4);
    CHECK(reader.manifest().steps[2].source_index == 14);
    CHECK(reader.manifest().steps[3].time == 0.75);
    for (size_t s = 0; s < 4; ++s) {
      const StepProduct truth = fixture_step(int(s));
      for (size_t v = 0; v < 2; ++v) {
        const std::string field = v == 0 ? "pressure" : "density";
        const bool gradients = v == 0;
        INFO("step " << s << " field " << field);
        ReadStats stats;
        const StepArrays read = unpack(reader.read_step(s, {field, gradients, true}, &stats));
        require_identical(read, unpack(assemble_host_step(truth, v, field, gradients, true)));
        CHECK(stats.bytes_read > 0);
        CHECK(check_step(read.view(), "read").empty());
      }
    }
    CHECK(reader.verify().empty());
  }
}

TEST_CASE("read_step fetches only what a scene needs", "[store]") {
  TempDir dir("store_needs");
  hv::test::write_fixture_store(dir.str("s"), 2, Codec::none);
  const StoreReader reader = StoreReader::open(dir.str("s"));
  ReadStats lean, full;
  const StepArrays a = unpack(reader.read_step(1, {"pressure", false, false}, &lean));
  const StepArrays b = unpack(reader.read_step(1, {"pressure", true, true}, &full));
  CHECK(a.vertex_gradients.empty());
  CHECK(b.vertex_gradients.size() == b.vertices.size());
  CHECK(a.kd_nodes.size() == 3);  // stage 1 alone
  CHECK(b.kd_nodes.size() == 5);  // grafted
  CHECK(b.kd_nodes[2].child_or_tet == 3);
  CHECK(lean.bytes_read < full.bytes_read);
  // Unknown field, missing gradients, out-of-range step: usage errors.
  CHECK(code_of([&] { reader.read_step(0, {"nope"}); }) == ExitCode::usage);
  CHECK(code_of([&] { reader.read_step(0, {"density", true}); }) == ExitCode::usage);
  CHECK(code_of([&] { reader.read_step(7, {"density"}); }) == ExitCode::usage);
  // Global ids: block 1's first tet names vertices after block 0's.
  const StepProduct truth = fixture_step(1);
  const auto offset = int32_t(truth.blocks[0].positions.size());
  CHECK(b.tets[truth.blocks[0].tets.size()].v[0] == truth.blocks[1].tets[0].v[0] + offset);
  CHECK(b.block_count == 4);
}

TEST_CASE("a variable's range over the store comes from the summaries alone", "[store]") {
  TempDir dir("store_range");
  hv::test::write_fixture_store(dir.str("s"), 3, Codec::zstd);
  const StoreReader reader = StoreReader::open(dir.str("s"));
  for (size_t v = 0; v < reader.manifest().variables.size(); ++v) {
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    for (size_t step = 0; step < reader.step_count(); ++step) {
      const StepArrays host = unpack(reader.read_step(step, {reader.manifest().variables[v].name}));
      lo = std::min(lo, host.value_min);
      hi = std::max(hi, host.value_max);
    }
    const auto [range_lo, range_hi] = reader.value_range(v);
    CHECK(range_lo == lo);
    CHECK(range_hi == hi);
    // The fixture's values grow with the step: the store's range is wider than step 0's.
    CHECK(range_hi > reader.read_summary(0).variables[v].value_max);
  }
}

TEST_CASE("damage to any section, the header, the table or a file is detected", "[store]") {
  TempDir dir("store_damage");
  const std::string store = dir.str("s");
  auto fresh = [&] { hv::test::write_fixture_store(store, 3, Codec::zstd); };
  fresh();
  std::vector<std::pair<std::string, SectionEntry>> targets;
  for (const std::string file : {"base.chunk", "step_000002.chunk"}) {
    const ChunkFile chunk = ChunkFile::open(store + "/" + file);
    for (const SectionEntry& e : chunk.sections()) targets.emplace_back(file, e);
  }
  REQUIRE(targets.size() >= 12);
  for (const auto& [file, entry] : targets) {
    const std::string label = std::string(section_kind_name(SectionKind(entry.kind)));
    INFO(file << " " << label << "[" << entry.variable << "]");
    fresh();
    flip_byte(store + "/" + file, entry.offset + entry.size / 2);
    const StoreReader reader = StoreReader::open(store);
    const std::vector<StoreProblem> problems = reader.verify();
    REQUIRE(!problems.empty());
    CHECK(problems.front().file == store + "/" + file);
    CHECK(problems.front().section.find(label) == 0);
    // The reader itself refuses the step when the section is one it reads.
    if (file != "base.chunk" && entry.variable != 1 &&
        entry.kind != uint32_t(SectionKind::gradients)) {
      CHECK(code_of([&] {
              reader.read_step(2, {"pressure", false, true});
            }) == ExitCode::corrupt_store);
    }
    if (entry.variable != 1) {
      CHECK(code_of([&] {
              reader.read_step(2, {"pressure", true, true});
            }) == ExitCode::corrupt_store);
    }
  }

  SECTION("header, table, truncation, missing chunk, edited manifest") {
    auto expect_damage = [&](const std::function<void()>& damage, const std::string& file) {
      fresh();
      damage();
      const StoreReader reader = StoreReader::open(store);
      const std::vector<StoreProblem> problems = reader.verify();
      REQUIRE(!problems.empty());
      CHECK(problems.front().file == store + "/" + file);
      CHECK(code_of([&] {
              reader.read_step(1, {"pressure", true, true});
            }) == ExitCode::corrupt_store);
    };
    expect_damage([&] { flip_byte(store + "/step_000001.chunk", 9); }, "step_000001.chunk");
    expect_damage([&] { flip_byte(store + "/step_000001.chunk", 64 + 20); }, "step_000001.chunk");
    expect_damage([&] { flip_byte(store + "/base.chunk", 30); }, "base.chunk");
    expect_damage(
        [&] {
          const std::string p = store + "/step_000001.chunk";
          std::filesystem::resize_file(p, std::filesystem::file_size(p) - 1);
        },
        "step_000001.chunk");
    expect_damage([&] { std::filesystem::remove(store + "/step_000001.chunk"); },
                  "step_000001.chunk");
    expect_damage(
        [&] {
          Manifest m = read_manifest(store);
          m.steps[1].chunk.bytes += 1;
          write_manifest(store, m);
        },
        "step_000001.chunk");
    // A manifest that is not JSON, or lacks a key, is refused at open.
    fresh();
    { std::ofstream(store + "/manifest.json") << "{\"format\": \"hv-store\""; }
    CHECK(code_of([&] { StoreReader::open(store); }) == ExitCode::corrupt_store);
    std::ofstream(store + "/manifest.json") << "{\"format\": \"hv-store\", \"format_version\": 1}";
    CHECK(code_of([&] { StoreReader::open(store); }) == ExitCode::corrupt_store);
  }
}

TEST_CASE("an existing store is kept unless --force or --resume", "[store]") {
  TempDir dir("store_dirs");
  const std::string store = dir.str("s");
  CHECK(prepare_store_directory(store, StoreOpenMode::fresh).created);
  hv::test::write_fixture_store(store, 2, Codec::none);
  CHECK(code_of([&] { prepare_store_directory(store, StoreOpenMode::fresh); }) == ExitCode::usage);
  CHECK(std::filesystem::exists(store + "/manifest.json"));

  // resume: what a dead writer left goes, the manifest and the chunks stay.
  const std::string half = store + "/.step_000005.chunk.tmp-" + hv::this_host() + "-4194305-7";
  const std::string foreign_host = store + "/.step_000006.chunk.tmp-otherhost-4194305-8";
  { std::ofstream(half) << "half"; }
  { std::ofstream(foreign_host) << "half"; }
  const std::string manifest_before = file_text(store + "/manifest.json");
  {
    const PreparedStore prepared = prepare_store_directory(store, StoreOpenMode::resume);
    CHECK(!prepared.created);
    CHECK(prepared.lock.held());
    CHECK(std::filesystem::exists(prepared.lock.path()));
    // Under the whole-store lock no other writer is at work: every leftover goes.
    CHECK(!std::filesystem::exists(half));
    CHECK(!std::filesystem::exists(foreign_host));
    CHECK(file_text(store + "/manifest.json") == manifest_before);
    // A second writer is refused while the first holds the store.
    CHECK(code_of([&] { prepare_store_directory(store, StoreOpenMode::resume); }) ==
          ExitCode::usage);
  }
  CHECK(!std::filesystem::exists(store + "/.hv-lock.store"));  // released
  const StoreWriter writer(store, hv::test::kFixtureFingerprint, Codec::none);
  CHECK(writer.verified_step_chunk(1).has_value());
  CHECK(writer.verified_base_chunk().has_value());
  CHECK(!writer.verified_step_chunk(2).has_value());  // never written
  REQUIRE(writer.existing_manifest().has_value());
  CHECK(writer.existing_manifest()->steps.size() == 2);
  const StoreWriter other(store, 42, Codec::none);
  CHECK(!other.verified_step_chunk(1).has_value());  // other settings
  CHECK(!other.verified_base_chunk().has_value());
  flip_byte(store + "/step_000001.chunk", 4096 + 3);
  CHECK(!writer.verified_step_chunk(1).has_value());  // damaged

  // The manifest is written only when every chunk it lists is there with its size.
  Manifest listed = *writer.existing_manifest();
  listed.steps[1].chunk.bytes += 1;
  CHECK_THROWS_WITH(writer.finish(listed),
                    Catch::Contains("step_000001.chunk") && Catch::Contains("no manifest written"));
  listed.steps[1].chunk.file = "step_000009.chunk";
  CHECK_THROWS_WITH(writer.finish(listed), Catch::Contains("step_000009.chunk"));
  CHECK(file_text(store + "/manifest.json") == manifest_before);

  // force: everything of the store goes (the lock too, once released).
  prepare_store_directory(store, StoreOpenMode::force);
  CHECK(std::filesystem::is_empty(store));

  // A directory holding other files is never touched.
  { std::ofstream(store + "/notes.txt") << "mine"; }
  CHECK(code_of([&] { prepare_store_directory(store, StoreOpenMode::force); }) == ExitCode::usage);
  CHECK(std::filesystem::exists(store + "/notes.txt"));
}
