#include "cli/commands.hpp"
#include "crnfrac/error.hpp"

namespace crnfrac::cli {

void add_bench(CLI::App& app) {
  auto* cmd = app.add_subcommand("bench", "(not yet implemented)");
  cmd->callback([] { throw InputError("crnfrac bench is not implemented yet"); });
}

}  // namespace crnfrac::cli
