// hv-render --set KEY=VALUE: any scene key from the command line, as if the scene file said
// it. KEY is the dotted key of docs/scene.md (image.size, transfer_function.range); VALUE is
// TOML (30, [1024, 576], "Viridis", true, [[0, 0], [1, 0.8]]), and a bare word that is not TOML
// is taken as a string (--set field=pressure). Each --set replaces what the file had at KEY;
// later ones win. The result is read and validated like the file, and a message about a value
// that came from --set names the --set it came from.
#pragma once

#include <string>
#include <vector>

#include <toml++/toml.h>

namespace hv {

// The source name the parsed values carry ("--set image.size=[64, 48]"), by which the scene
// reader tells them from the file's.
inline constexpr const char* kSetSourcePrefix = "--set ";

// Inserts each "KEY=VALUE" into `root`, creating the tables on the way. Throws
// hv::Error(usage) naming the --set when it has no '=', a bad key, a value that is not TOML,
// or a key below a value that is not a table.
void apply_scene_overrides(toml::table& root, const std::vector<std::string>& overrides);

}  // namespace hv
