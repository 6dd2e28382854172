#include "cli/commands.hpp"
#include "crnfrac/error.hpp"

namespace crnfrac::cli {

void add_elastic(CLI::App& app) {
  auto* cmd = app.add_subcommand("elastic", "(not yet implemented)");
  cmd->callback([] { throw InputError("crnfrac elastic is not implemented yet"); });
}

}  // namespace crnfrac::cli
