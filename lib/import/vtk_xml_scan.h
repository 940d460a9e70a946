// A light scanner for VTK XML files (.pvd, .vtu, .vtm, .vthb, .vti) that reads only the XML
// markup, never the heavy data. It serves three purposes: parsing the .pvd (VTK has no reader
// for it), listing arrays without reading them, and checking a file before VTK touches it:
// VTK 9.1 allocates from declared sizes and aborts the process on some corrupt binary data, so
// every appended-data block header is checked against the declared counts and the file size.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace hv {

struct XmlTag {
  std::string name;
  std::map<std::string, std::string> attributes;
  int line = 0;
  int depth = 0;  // nesting depth of the element (VTKFile is 0)
  bool closing = false;
  bool self_closing = false;
  uint64_t begin = 0, end = 0;  // byte offsets in the file of the '<' and after the '>'

  const std::string* find(const std::string& key) const;
  // The attribute, or an Error(invalid_input) "<path>:<line>: <tag> has no '<key>' attribute".
  const std::string& require(const std::string& key, const std::string& path) const;
};

struct VtkXmlFile {
  std::string path;
  uint64_t file_size = 0;
  std::string type;          // the VTKFile `type` attribute
  std::vector<XmlTag> tags;  // start, empty and end tags in document order
  int header_bytes = 4;      // header_type UInt32 (4) or UInt64 (8)
  bool compressed = false;   // a compressor attribute is present
  std::string compressor;    // its value ("vtkZLibDataCompressor", ...)
  bool little_endian = true;
  bool has_appended = false;      // an <AppendedData> section exists
  std::string appended_encoding;  // "raw" or "base64"
  uint64_t appended_begin = 0;    // first byte after the '_' marker
  uint64_t appended_end = 0;      // first byte of the closing </AppendedData>
};

// Reads the markup of `path` (stopping at the appended data) and checks that the file is a
// complete VTKFile: it exists, is not empty, the markup is well formed and the closing tags are
// present. `expected_type` (e.g. "UnstructuredGrid") is checked when non-empty; `what` names
// the role of the file in messages ("near-body block", "AMR patch").
VtkXmlFile scan_vtk_xml(const std::string& path, const std::string& expected_type,
                        const std::string& what);

// Checks every binary DataArray (appended raw or base64, inline base64) against the data it
// declares, before VTK allocates from its header: tuple counts implied by the enclosing Piece
// (NumberOfPoints, NumberOfCells, Extent) or NumberOfTuples, times components and type size,
// must equal the size in the block header; an uncompressed array's bytes and a compressed
// array's compressed blocks must be present in the file; each compressed block may claim at
// most what its compressor can expand to (zlib 1032:1, LZ4 255:1, LZMA taken as 16384:1).
// Throws Error(invalid_input) naming the file, the line, the array and the numbers.
void check_vtk_xml_sizes(const VtkXmlFile& file);

// Size in bytes of a VTK XML scalar type name ("Float32", "Int64", ...), 0 when unknown.
int vtk_xml_type_size(const std::string& type);

// The directory part of a path, with a trailing '/', or "" for a bare name.
std::string directory_of(const std::string& path);
// `name` when absolute, else `directory` + `name`.
std::string join_path(const std::string& directory, const std::string& name);

}  // namespace hv
