#include "cli/commands.hpp"
#include "crnfrac/error.hpp"

namespace crnfrac::cli {

void add_griffith(CLI::App& app) {
  auto* cmd = app.add_subcommand("griffith", "(not yet implemented)");
  cmd->callback([] { throw InputError("crnfrac griffith is not implemented yet"); });
}

}  // namespace crnfrac::cli
