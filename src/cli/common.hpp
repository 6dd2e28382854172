#pragma once
// Pieces every subcommand shares: model options, rank-0 printing, JSON records.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "crnfrac/material.hpp"
#include "crnfrac/model.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

// --a, --k-r, --k-theta, --break-ratio, --mass, with the paper's defaults.
void add_model_options(CLI::App* cmd, Model& model);

// An input file option that must name an existing file (checked by CLI11, one-line error).
CLI::Option* add_input_file(CLI::App* cmd, std::string& path, const std::string& what);

// Numeric options: finite numbers in a range, with a one-line message naming the range (CLI11's
// PositiveNumber prints the whole range of double instead, and its Range lets NaN through).
CLI::Validator number_in(double lo, double hi, const std::string& range);
extern const CLI::Validator positive;      // finite, > 0
extern const CLI::Validator non_negative;  // finite, >= 0
extern const CLI::Validator finite;        // any finite number

// Collective, before any work: every output must be writable (its folder exists; it is not a
// directory, device or other non-regular file), and none may be one of the inputs (same file by
// path or inode, which the write would destroy). Empty names are skipped. InputError otherwise.
void check_outputs(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs);

// Collective: runs `work` (writing a file) on rank 0 only; its InputError is raised on every rank.
void on_root(const std::function<void()>& work);

// Prints on rank 0 only.
template <typename... Args>
void say(fmt::format_string<Args...> format, Args&&... args) {
  if (is_root()) fmt::print(format, std::forward<Args>(args)...);
}

void print_json(const nlohmann::json& record);  // rank 0, stdout, indented

// What a speed figure was measured on: {"cpu": the CPU's model name as lscpu prints it,
// "compiler", "flags"} of this build.
nlohmann::json machine_record();

}  // namespace crnfrac::cli
