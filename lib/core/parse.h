// Parsers for the small languages of the command line. Each throws hv::Error(usage) with a
// message naming the text and what is wrong.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hv {

// "0-263:2", "5", "1,4,9", "0-10,20-30:5": ranges are inclusive, ":S" is the stride (S >= 1).
// Returns the indices in the order written, duplicates removed (first occurrence kept).
std::vector<int64_t> parse_index_list(const std::string& text);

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
