#pragma once
// Pieces every subcommand shares: model options, rank-0 printing, JSON records.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "crnfrac/material.hpp"
#include "crnfrac/model.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

// --a, --k-r, --k-theta, --break-ratio, --mass, with the paper's defaults.
void add_model_options(CLI::App* cmd, Model& model);

// An input file option that must name an existing file (checked by CLI11, one-line error).
CLI::Option* add_input_file(CLI::App* cmd, std::string& path, const std::string& what);

// Accepts numbers > 0 and says so when it rejects one (CLI11's PositiveNumber prints the whole
// range of double instead).
extern const CLI::Validator positive;

// Prints on rank 0 only.
template <typename... Args>
void say(fmt::format_string<Args...> format, Args&&... args) {
  if (is_root()) fmt::print(format, std::forward<Args>(args)...);
}

void print_json(const nlohmann::json& record);  // rank 0, stdout, indented

}  // namespace crnfrac::cli
