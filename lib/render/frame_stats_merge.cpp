#include "render/frame_stats_merge.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace hv {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json read_json(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(ExitCode::usage, "{}: cannot open", path.string());
  std::stringstream text;
  text << in.rdbuf();
  json j = json::parse(text.str(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object() || !j.contains("frames") || !j["frames"].is_array() ||
      !j.contains("block") || !j.contains("movie_frames") || !j.contains("totals"))
    fail(ExitCode::usage, "{}: not an hv-render --stats file of a shard", path.string());
  return j;
}

// The keys that say which movie a shard rendered: equal across the shards of one movie.
constexpr const char* kMovieKeys[] = {"store",      "scene",       "field",  "method",
                                      "width",      "height",      "output", "step_mode",
                                      "frame_rate", "movie_frames"};

}  // namespace

std::string shard_stats_path(const std::string& path, const Shard& shard) {
  const fs::path p(path);
  return (p.parent_path() / fmt::format("{}.shard_{:04d}_of_{:04d}{}", p.stem().string(),
                                        shard.index, shard.count, p.extension().string()))
      .string();
}

MergedStats merge_frame_stats(const std::string& path) {
  const fs::path target(path);
  const fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  const std::regex pattern(
      std::regex_replace(target.stem().string(), std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)") +
      R"(\.shard_(\d+)_of_(\d+))" +
      std::regex_replace(target.extension().string(), std::regex(R"([.^$|()\[\]{}*+?\\])"),
                         R"(\$&)"));
  std::map<int64_t, std::map<int64_t, fs::path>> by_count;  // N -> I -> file
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::smatch m;
    const std::string name = it->path().filename().string();
    if (std::regex_match(name, m, pattern))
      by_count[std::stoll(m[2].str())][std::stoll(m[1].str())] = it->path();
  }
  if (by_count.empty())
    fail(ExitCode::usage,
         "--merge-stats {}: no shard's stats there ({}.shard_I_of_N{} from hv-render --shard "
         "I/N --stats {})",
         path, (dir / target.stem()).string(), target.extension().string(), path);
  if (by_count.size() > 1)
    fail(ExitCode::usage,
         "--merge-stats {}: stats of runs with {} and {} shards are there; remove the older "
         "run's",
         path, by_count.begin()->first, by_count.rbegin()->first);
  const int64_t count = by_count.begin()->first;
  const auto& files = by_count.begin()->second;
  std::string missing;
  for (int64_t i = 0; i < count; ++i)
    if (!files.count(i)) missing += fmt::format("{}{}/{}", missing.empty() ? "" : ", ", i, count);
  if (!missing.empty())
    fail(ExitCode::usage,
         "--merge-stats {}: no stats of shard{} {}: rerun {} with the same --stats", path,
         missing.find(',') == std::string::npos ? "" : "s", missing,
         missing.find(',') == std::string::npos ? "it" : "them");

  json merged;
  json frames = json::array(), failed = json::array(), shards = json::array();
  json totals = {{"frames", 0},     {"rendered", 0},    {"skipped", 0},     {"failed", 0},
                 {"bytes_read", 0}, {"load_ms", 0.0},   {"render_ms", 0.0}, {"write_ms", 0.0},
                 {"rays", 0},       {"nan_samples", 0}, {"bound_hits", 0},  {"wall_s", 0.0}};
  double wait_ms = 0, cache_load_ms = 0;
  bool cached = false;
  int64_t next_frame = 0;
  std::string missing_files;
  for (const auto& [index, file] : files) {
    const json shard = read_json(file);
    if (index == 0) {
      merged = shard;
    } else {
      for (const char* key : kMovieKeys)
        if (shard.value(key, json()) != merged.value(key, json()))
          fail(ExitCode::usage,
               "--merge-stats {}: {} renders another movie than shard 0 ({}: {} against {})", path,
               file.string(), key, shard.value(key, json()).dump(),
               merged.value(key, json()).dump());
    }
    const int64_t first = shard["block"].value("first", int64_t(-1));
    const int64_t block_count = shard["block"].value("count", int64_t(-1));
    if (first != next_frame)
      fail(ExitCode::usage,
           "--merge-stats {}: {} starts at frame {}, where frame {} comes next: the shards "
           "do not tile the movie",
           path, file.string(), first, next_frame);
    next_frame = first + block_count;
    if (static_cast<int64_t>(shard["frames"].size()) != block_count)
      fail(ExitCode::usage,
           "--merge-stats {}: {} lists {} of its {} frames (stopped early?): rerun shard {}/{}",
           path, file.string(), shard["frames"].size(), block_count, index, count);
    for (const json& f : shard["frames"]) {
      const std::string status = f.value("status", "");
      if (status == "failed") failed.push_back(f["frame"]);
      if (status != "failed")
        for (const json& name : f.value("files", json::array()))
          if (!fs::exists(name.get<std::string>(), ec))
            missing_files += (missing_files.empty() ? "" : ", ") + name.get<std::string>();
      frames.push_back(f);
    }
    const json& t = shard["totals"];
    for (const char* key : {"frames", "rendered", "skipped", "failed", "bytes_read", "rays",
                            "nan_samples", "bound_hits"})
      totals[key] = totals[key].get<int64_t>() + t.value(key, int64_t(0));
    for (const char* key : {"load_ms", "render_ms", "write_ms"})
      totals[key] = totals[key].get<double>() + t.value(key, 0.0);
    totals["wall_s"] = std::max(totals["wall_s"].get<double>(), t.value("wall_s", 0.0));
    if (t.contains("cache_load_ms")) {
      cached = true;
      wait_ms += t.value("wait_ms", 0.0);
      cache_load_ms += t.value("cache_load_ms", 0.0);
    }
    if (shard.contains("range") && merged.contains("range") && shard["range"] != merged["range"])
      fail(ExitCode::usage, "--merge-stats {}: {} used the colour range {} and shard 0 {}", path,
           file.string(), shard["range"].dump(), merged["range"].dump());
    shards.push_back({{"shard", fmt::format("{}/{}", index, count)},
                      {"file", file.filename().string()},
                      {"first", first},
                      {"count", block_count},
                      {"wall_s", t.value("wall_s", 0.0)},
                      {"exit_code", shard.value("exit_code", 0)}});
  }
  const int64_t movie_frames = merged["movie_frames"].get<int64_t>();
  if (next_frame != movie_frames)
    fail(ExitCode::usage, "--merge-stats {}: the shards end at frame {} of a movie of {}", path,
         next_frame, movie_frames);
  if (!missing_files.empty())
    fail(ExitCode::usage,
         "--merge-stats {}: frames the stats list are gone: {}; rerun their shards", path,
         missing_files);
  if (cached) {
    totals["wait_ms"] = wait_ms;
    totals["cache_load_ms"] = cache_load_ms;
    totals["load_hidden_share"] =
        cache_load_ms > 0 ? std::clamp(1.0 - wait_ms / cache_load_ms, 0.0, 1.0) : 1.0;
  }
  MergedStats result;
  result.frames = totals["frames"].get<int64_t>();
  result.rendered = totals["rendered"].get<int64_t>();
  result.skipped = totals["skipped"].get<int64_t>();
  result.failed = totals["failed"].get<int64_t>();
  result.shards = count;
  result.exit_code = result.failed == 0                     ? 0
                     : result.rendered + result.skipped > 0 ? static_cast<int>(ExitCode::partial)
                                                            : static_cast<int>(ExitCode::runtime);
  merged["frames"] = frames;
  merged["failed"] = failed;
  merged["totals"] = totals;
  merged["block"] = {{"first", 0}, {"count", movie_frames}};
  merged["shards"] = shards;
  merged["exit_code"] = result.exit_code;
  merged.erase("interrupted_by_signal");
  write_file_atomically(path, merged.dump(2) + "\n");
  return result;
}

}  // namespace hv
