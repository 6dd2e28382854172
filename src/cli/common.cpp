#include "cli/common.hpp"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <optional>

#include "crnfrac/error.hpp"
#include "crnfrac/version.hpp"

namespace crnfrac::cli {

CLI::Validator number_in(double lo, double hi, const std::string& range) {
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        double value = NAN;
        try {
          std::size_t used = 0;
          value = std::stod(text, &used);
          if (used != text.size()) value = NAN;
        } catch (const std::exception&) {
        }
        if (!std::isfinite(value))
          return fmt::format("must be a finite number{}, got '{}'", range == "finite" ? "" : " " + range, text);
        return value >= lo && value <= hi ? std::string{} : fmt::format("must be {}, got {}", range, text);
      },
      range);
}

const CLI::Validator positive = number_in(std::numeric_limits<double>::denorm_min(), INFINITY, "> 0");
const CLI::Validator non_negative = number_in(0.0, INFINITY, ">= 0");
const CLI::Validator finite = number_in(-INFINITY, INFINITY, "finite");

namespace {

// Why `output` cannot be written, or nothing.
std::optional<std::string> output_problem(const std::string& output, const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path path(output);
  const fs::file_status status = fs::status(path, ec);
  if (fs::exists(status) && !fs::is_regular_file(status))
    return fmt::format("{}: cannot write: it exists and is not a regular file ({})", output,
                       fs::is_directory(status) ? "a directory" : "a device, pipe or socket");
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!fs::is_directory(folder, ec)) return fmt::format("{}: cannot write: the folder {} does not exist", output, folder.string());
  if (::access(folder.c_str(), W_OK | X_OK) != 0)
    return fmt::format("{}: cannot write into the folder {}: {}", output, folder.string(), system_reason(errno));
  for (const std::string& input : inputs) {
    if (input.empty()) continue;
    const bool same = fs::exists(status) ? fs::equivalent(path, input, ec)
                                         : fs::weakly_canonical(path, ec) == fs::weakly_canonical(input, ec);
    if (same) return fmt::format("{}: the output is the input {}: writing it would destroy the input", output, input);
  }
  return std::nullopt;
}

}  // namespace

void check_outputs(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs) {
  std::optional<std::string> problem;
  if (is_root())
    for (const std::string& output : outputs)
      if (!output.empty() && !problem) problem = output_problem(output, inputs);
  raise_if_any(MPI_COMM_WORLD, problem);
}

void on_root(const std::function<void()>& work) {
  std::optional<std::string> error;
  if (is_root()) {
    try {
      work();
    } catch (const InputError& e) {
      error = e.what();
    }
  }
  raise_if_any(MPI_COMM_WORLD, error);
}

void add_model_options(CLI::App* cmd, Model& model) {
  cmd->add_option("--a", model.a, "rest bond length a")->capture_default_str()->check(positive);
  cmd->add_option("--k-r", model.k_r, "bond stiffness k_r")->capture_default_str()->check(positive);
  cmd->add_option("--k-theta", model.k_theta, "bond-bending stiffness k_theta")->capture_default_str()->check(non_negative);
  cmd->add_option("--break-ratio", model.break_ratio, "bonds break past eps = ratio * a")
      ->capture_default_str()->check(number_in(std::nextafter(1.0, 2.0), INFINITY, "> 1"));
  cmd->add_option("--mass", model.mass, "atom mass m")->capture_default_str()->check(positive);
}

CLI::Option* add_input_file(CLI::App* cmd, std::string& path, const std::string& what) {
  return cmd->add_option("input", path, what)->required()->check(CLI::ExistingFile);
}

void print_json(const nlohmann::json& record) {
  if (is_root()) std::cout << record.dump(2) << std::endl;
}

namespace {
// lscpu's "Model name" is the "model name" line of /proc/cpuinfo on x86.
std::string cpu_model_name() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  for (std::string line; std::getline(cpuinfo, line);)
    if (line.starts_with("model name")) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(" \t", colon + 1));
    }
  return "unknown";
}
}  // namespace

nlohmann::json machine_record() {
  return {{"cpu", cpu_model_name()}, {"compiler", kCompiler}, {"flags", kCompileFlags}};
}

}  // namespace crnfrac::cli
