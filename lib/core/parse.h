// Parsers for the small languages of the command line. Each throws hv::Error(usage) with a
// message naming the text and what is wrong.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hv {

enum class Repeats {
  drop,  // a set of indices (hv-preprocess --steps): the first occurrence of each is kept
  keep,  // a sequence (hv-render --steps): "0,0,0" is three entries
};

// "0-263:2", "5", "1,4,9", "0-10,20-30:5": ranges are inclusive, ":S" is the stride (S >= 1).
// Returns the indices in the order written. Messages start with "FLAG TEXT: " when `flag` is
// given ("--steps 5-2: range 5-2 runs backwards"), with "index list 'TEXT': " otherwise.
std::vector<int64_t> parse_index_list(const std::string& text, Repeats repeats = Repeats::drop,
                                      const std::string& flag = {});

struct ImageSize {
  int width = 0;
  int height = 0;
};
// "1024x1024" (also "1024X768"); each side 1..32768.
ImageSize parse_image_size(const std::string& text);

// "8GiB", "512MiB", "1.5G", "100000": bytes. Binary (KiB, MiB, GiB, TiB) and decimal (K, M,
// G, T, KB, MB, GB, TB) suffixes; no suffix means bytes.
uint64_t parse_byte_size(const std::string& text);

// 1536 -> "1.50 KiB"
std::string format_bytes(uint64_t bytes);

}  // namespace hv
