#include "import/cgns_file_check.h"

#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include "core/error.h"

namespace hv {

namespace {

constexpr std::array<unsigned char, 8> kHdf5Signature = {0x89, 'H',  'D',  'F',
                                                         '\r', '\n', 0x1a, '\n'};

uint64_t little_endian(const unsigned char* bytes, int size) {
  uint64_t value = 0;
  for (int i = size - 1; i >= 0; --i) value = (value << 8) | bytes[i];
  return value;
}

// The end-of-file address the HDF5 superblock at `offset` declares (relative to the base
// address), or 0 when the superblock version is one hv does not know (HDF5 then decides).
uint64_t hdf5_declared_end(std::ifstream& in, uint64_t offset, uint64_t* base_address) {
  unsigned char head[128] = {};
  in.clear();
  in.seekg(static_cast<std::streamoff>(offset));
  in.read(reinterpret_cast<char*>(head), sizeof(head));
  const std::streamsize got = in.gcount();
  const int version = head[8];
  if (version == 0 || version == 1) {
    // signature 8, versions 4 bytes, reserved 1, offset size, length size, reserved 1,
    // K values 4, flags 4, [v1: 4 more], then base, free-space, end-of-file addresses.
    const int offset_size = head[13];
    const int start = version == 0 ? 24 : 28;
    if ((offset_size != 4 && offset_size != 8) || got < start + 3 * offset_size) return 0;
    *base_address = little_endian(head + start, offset_size);
    return little_endian(head + start + 2 * offset_size, offset_size);
  }
  if (version == 2 || version == 3) {
    // signature 8, version 1, offset size 1, length size 1, flags 1, then base, extension,
    // end-of-file addresses.
    const int offset_size = head[9];
    if ((offset_size != 4 && offset_size != 8) || got < 12 + 3 * offset_size) return 0;
    *base_address = little_endian(head + 12, offset_size);
    return little_endian(head + 12 + 2 * offset_size, offset_size);
  }
  return 0;
}

}  // namespace

void check_cgns_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ExitCode::invalid_input, "{}: no such CGNS file", path);
  if (!fs::is_regular_file(path, ec))
    fail(ExitCode::invalid_input, "{}: not a regular file (a CGNS file was expected)", path);
  const uint64_t size = fs::file_size(path, ec);
  if (ec || size == 0) fail(ExitCode::invalid_input, "{}: the CGNS file is empty", path);
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(ExitCode::invalid_input, "{}: cannot open the CGNS file for reading", path);

  // HDF5 looks for its signature at 0, 512, 1024, 2048, ... (a user block may come first).
  for (uint64_t offset = 0; offset + kHdf5Signature.size() <= size;
       offset = offset == 0 ? 512 : offset * 2) {
    std::array<unsigned char, 8> signature{};
    in.clear();
    in.seekg(static_cast<std::streamoff>(offset));
    in.read(reinterpret_cast<char*>(signature.data()), signature.size());
    if (signature != kHdf5Signature) continue;
    uint64_t base = 0;
    const uint64_t end = hdf5_declared_end(in, offset, &base);
    if (end != 0 && base + end > size)
      fail(ExitCode::invalid_input,
           "{}: truncated: the file has {} bytes but its HDF5 superblock says {} (an incomplete "
           "copy or an interrupted write)",
           path, size, base + end);
    return;
  }
  // The ADF format (CGNS before HDF5) opens with a "@(#)ADF Database" what-string.
  char adf[32] = {};
  in.clear();
  in.seekg(0);
  in.read(adf, sizeof(adf));
  if (std::string(adf, static_cast<size_t>(in.gcount())).find("ADF Database") != std::string::npos)
    return;
  fail(ExitCode::invalid_input,
       "{}: not a CGNS file (neither the HDF5 signature nor an ADF header is there)", path);
}

}  // namespace hv
