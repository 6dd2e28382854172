#include "cli/commands.hpp"
#include "crnfrac/error.hpp"

namespace crnfrac::cli {

void add_fracture(CLI::App& app) {
  auto* cmd = app.add_subcommand("fracture", "(not yet implemented)");
  cmd->callback([] { throw InputError("crnfrac fracture is not implemented yet"); });
}

}  // namespace crnfrac::cli
