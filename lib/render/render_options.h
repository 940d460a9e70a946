// The closed sets a user chooses from on the command line and in scene files, parsed into enums
// here and nowhere else: the backend (device), the method, the GPU's AMR storage and its
// multi-pass launch. Names are the flags' words; parse_* throws Error(usage) naming `where`
// (a flag, or a scene file's key with its line) and the accepted words.
#pragma once

#include <optional>
#include <string>

#include "kernels/render_params.h"

namespace hv {

Method parse_method(const std::string& text, const std::string& where);
const char* method_name(Method method);  // "single", "multi", "reference"

AmrStorage parse_amr_storage(const std::string& text, const std::string& where);
const char* amr_storage_name(AmrStorage storage);  // "linear", "texture", "packed"

// Multi-pass on a backend: one launch per peeling pass over all pixels (the paper's structure),
// or every pixel's whole loop in one launch.
enum class MultiPassLaunch { per_pass, one_kernel };
MultiPassLaunch parse_multi_pass_launch(const std::string& text, const std::string& where);
const char* multi_pass_launch_name(MultiPassLaunch launch);  // "per-pass", "one-kernel"

enum class Device { cpu, cuda };
Device parse_device(const std::string& text, const std::string& where);
const char* device_name(Device device);  // "cpu", "cuda"

// Where and how frames are rendered; unset choices take the backend's default: the CPU reads
// the AMR linearly and runs each pixel's peel loop in one go (cache locality); the GPU uses
// texture objects and a launch per pass.
struct DeviceOptions {
  Device device = Device::cpu;
  std::optional<AmrStorage> amr_storage = std::nullopt;
  std::optional<MultiPassLaunch> multi_pass_launch = std::nullopt;
  // The CUDA device, an index among the visible ones: --device cuda:K, or the one the launcher's
  // local rank picks (core/launcher.h choose_cuda_device); unset: the first.
  std::optional<int> cuda_device = std::nullopt;
};

// The flags --device (cpu, cuda or cuda:K), --amr-storage and --multi-pass-launch at once; an
// empty string leaves the choice to the backend.
DeviceOptions parse_device_options(const std::string& device, const std::string& amr_storage,
                                   const std::string& multi_pass_launch);

}  // namespace hv
