#include "render/render_options.h"

#include <charconv>

#include "core/error.h"

namespace hv {

Method parse_method(const std::string& text, const std::string& where) {
  if (text == "single" || text == "single_pass") return Method::single_pass;
  if (text == "multi" || text == "multi_pass") return Method::multi_pass;
  if (text == "reference") return Method::reference;
  fail(ExitCode::usage, "{}: method \"{}\" is not one of single, multi, reference", where, text);
}

const char* method_name(Method method) {
  switch (method) {
    case Method::single_pass:
      return "single";
    case Method::multi_pass:
      return "multi";
    case Method::reference:
      return "reference";
  }
  return "?";
}

AmrStorage parse_amr_storage(const std::string& text, const std::string& where) {
  if (text == "linear") return AmrStorage::linear;
  if (text == "texture") return AmrStorage::texture;
  if (text == "packed") return AmrStorage::packed;
  fail(ExitCode::usage, "{}: AMR storage \"{}\" is not one of linear, texture, packed", where,
       text);
}

const char* amr_storage_name(AmrStorage storage) {
  switch (storage) {
    case AmrStorage::linear:
      return "linear";
    case AmrStorage::texture:
      return "texture";
    case AmrStorage::packed:
      return "packed";
  }
  return "?";
}

MultiPassLaunch parse_multi_pass_launch(const std::string& text, const std::string& where) {
  if (text == "per-pass") return MultiPassLaunch::per_pass;
  if (text == "one-kernel") return MultiPassLaunch::one_kernel;
  fail(ExitCode::usage, "{}: multi-pass launch \"{}\" is not one of per-pass, one-kernel", where,
       text);
}

const char* multi_pass_launch_name(MultiPassLaunch launch) {
  return launch == MultiPassLaunch::per_pass ? "per-pass" : "one-kernel";
}

Device parse_device(const std::string& text, const std::string& where) {
  if (text == "cpu") return Device::cpu;
  if (text == "cuda") return Device::cuda;
  fail(ExitCode::usage, "{}: device \"{}\" is not one of cpu, cuda", where, text);
}

const char* device_name(Device device) {
  return device == Device::cpu ? "cpu" : "cuda";
}

DeviceOptions parse_device_options(const std::string& device, const std::string& amr_storage,
                                   const std::string& multi_pass_launch) {
  DeviceOptions options;
  const size_t colon = device.find(':');
  options.device = parse_device(device.substr(0, colon), "--device");
  if (colon != std::string::npos) {
    const std::string index = device.substr(colon + 1);
    int value = -1;
    const auto [end, ec] = std::from_chars(index.data(), index.data() + index.size(), value);
    if (options.device != Device::cuda || index.empty() || ec != std::errc() ||
        end != index.data() + index.size() || value < 0)
      fail(ExitCode::usage, "--device {}: expected cpu, cuda or cuda:K (K a device number from 0)",
           device);
    options.cuda_device = value;
  }
  if (!amr_storage.empty()) options.amr_storage = parse_amr_storage(amr_storage, "--amr-storage");
  if (!multi_pass_launch.empty())
    options.multi_pass_launch = parse_multi_pass_launch(multi_pass_launch, "--multi-pass-launch");
  return options;
}

}  // namespace hv
