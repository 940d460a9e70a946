// StoreReader: the one way into a store, shared by the renderer, the cache and hv-inspect.
// open() reads and checks the manifest; read_step() reads only the sections a scene needs
// (one variable, gradients when asked, KD stage 2 when asked), checks every checksum, size
// and index, rebuilds the step from the base chunk and its delta, and fills a HostStep whose
// view() is a valid StepView. Damage is Error(corrupt_store) naming the file and section.
// read_step is thread-safe; the decoded base chunk is loaded once and shared.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "store/host_step.h"
#include "store/manifest.h"
#include "store/store_sections.h"
#include "store/store_types.h"

namespace hv {

struct ReadStats {
  uint64_t bytes_read = 0;
  double read_s = 0, decompress_s = 0, reconstruct_s = 0;
};

// One problem found by verify(): the file, the section (empty for file-level damage) and what.
struct StoreProblem {
  std::string file;
  std::string section;
  std::string message;
};

class StoreReader {
 public:
  static StoreReader open(const std::string& store_dir);

  const Manifest& manifest() const;
  size_t step_count() const;
  const std::string& directory() const;
  std::string chunk_path(size_t step) const;
  std::string base_path() const;

  // `page_locked`: the step's buffer is page-locked (a GPU level will copy it).
  HostStep read_step(size_t step, const StepNeeds& needs, ReadStats* stats = nullptr,
                     bool page_locked = false) const;

  // The step's summary section alone (counts, modes, ranges), for hv-inspect.
  StepSummary read_summary(size_t step) const;
  // Min and max of variable `variable` over every step, from the summary sections alone (a
  // few KiB per step): the renderer's automatic colour range, the same for every piece of a
  // movie. Steps without a finite value (range 0, 0) count only when all are such; steps whose
  // summary cannot be read are left out (logged), unless no step can be read.
  std::pair<float, float> value_range(size_t variable) const;
  // The values below which the fractions lo_fraction and hi_fraction of all of variable
  // `variable`'s values over every step lie, from the summaries' histograms: an automatic
  // range that one peak cannot flatten. Nothing for a store written before the histograms.
  // Steps whose summary cannot be read are left out as for value_range.
  std::optional<std::pair<float, float>> value_quantiles(size_t variable, double lo_fraction,
                                                         double hi_fraction) const;
  // The bytes read_step(step, needs) reads from the chunk (the sections it needs, from the
  // chunk's section table), for hv-render --dry-run.
  uint64_t step_read_bytes(size_t step, const StepNeeds& needs) const;
  // Every block and variable of a step (gradients included), for hv-inspect and tests.
  StepProduct read_product(size_t step) const;
  // The decoded base chunk.
  std::shared_ptr<const StepProduct> base() const;

  // Everything: file sizes and checksums against the manifest, every section's checksums and
  // payload, every step rebuilt with every variable and checked as read_step checks it.
  // Returns the problems, at most one per file, in store order; empty when intact.
  std::vector<StoreProblem> verify() const;

 private:
  // The summaries of every step that can be read, the others logged as left out of `what`;
  // throws the first error when none can be read.
  std::vector<StepSummary> readable_summaries(const std::string& what) const;
  struct State;
  explicit StoreReader(std::shared_ptr<State> state) : state_(std::move(state)) {}
  StepProduct read_parts(size_t step, int variable, bool gradients, bool kd_stage2,
                         SectionTiming* timing) const;
  std::shared_ptr<State> state_;
};

}  // namespace hv
