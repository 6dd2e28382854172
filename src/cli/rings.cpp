#include "cli/commands.hpp"
#include "crnfrac/error.hpp"

namespace crnfrac::cli {

void add_rings(CLI::App& app) {
  auto* cmd = app.add_subcommand("rings", "(not yet implemented)");
  cmd->callback([] { throw InputError("crnfrac rings is not implemented yet"); });
}

}  // namespace crnfrac::cli
