#include "cli/commands.hpp"
#include "crnfrac/error.hpp"

namespace crnfrac::cli {

void add_export(CLI::App& app) {
  auto* cmd = app.add_subcommand("export", "(not yet implemented)");
  cmd->callback([] { throw InputError("crnfrac export is not implemented yet"); });
}

}  // namespace crnfrac::cli
