#include "cli/common.hpp"

#include <iostream>

namespace crnfrac::cli {

const CLI::Validator positive(
    [](std::string& text) -> std::string {
      double value = 0.0;
      try {
        std::size_t used = 0;
        value = std::stod(text, &used);
        if (used != text.size()) return "must be a number > 0, got '" + text + "'";
      } catch (const std::exception&) {
        return "must be a number > 0, got '" + text + "'";
      }
      return value > 0.0 ? std::string{} : "must be > 0, got " + text;
    },
    "> 0");

void add_model_options(CLI::App* cmd, Model& model) {
  cmd->add_option("--a", model.a, "rest bond length a")->capture_default_str();
  cmd->add_option("--k-r", model.k_r, "bond stiffness k_r")->capture_default_str();
  cmd->add_option("--k-theta", model.k_theta, "bond-bending stiffness k_theta")->capture_default_str();
  cmd->add_option("--break-ratio", model.break_ratio, "bonds break past eps = ratio * a")->capture_default_str();
  cmd->add_option("--mass", model.mass, "atom mass m")->capture_default_str();
}

CLI::Option* add_input_file(CLI::App* cmd, std::string& path, const std::string& what) {
  return cmd->add_option("input", path, what)->required()->check(CLI::ExistingFile);
}

void print_json(const nlohmann::json& record) {
  if (is_root()) std::cout << record.dump(2) << std::endl;
}

}  // namespace crnfrac::cli
