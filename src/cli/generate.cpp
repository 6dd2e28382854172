#include "cli/commands.hpp"
#include "crnfrac/error.hpp"

namespace crnfrac::cli {

void add_generate(CLI::App& app) {
  auto* cmd = app.add_subcommand("generate", "(not yet implemented)");
  cmd->callback([] { throw InputError("crnfrac generate is not implemented yet"); });
}

}  // namespace crnfrac::cli
