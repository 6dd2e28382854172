#include "cli/commands.hpp"
#include "crnfrac/error.hpp"

namespace crnfrac::cli {

void add_import(CLI::App& app) {
  auto* cmd = app.add_subcommand("import", "(not yet implemented)");
  cmd->callback([] { throw InputError("crnfrac import is not implemented yet"); });
}

}  // namespace crnfrac::cli
