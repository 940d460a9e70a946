// What the preprocessor asks of an importer, whatever the input format: which arrays to read
// and what to do with cells hv cannot use.
#pragma once

#include <string>
#include <vector>

namespace hv {

struct ImportOptions {
  bool skip_unsupported_cells = false;  // drop (and count) cells hv cannot use, else reject
  std::vector<std::string> fields;      // empty: all arrays; may name "<v>_magnitude"
  std::vector<std::string> magnitudes;  // vector arrays that also get "<name>_magnitude"
};

}  // namespace hv
