// crnfrac: dynamic mode-I fracture of 2D continuous random networks. main only sets up MPI and
// dispatches to the subcommands in src/cli/; user errors exit with status 2 on every rank.
#include <mpi.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>

#include "cli/commands.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/resistance.hpp"
#include "crnfrac/version.hpp"

int main(int argc, char** argv) {
  crnfrac::set_mpi_transport_defaults();
  MPI_Init(&argc, &argv);
  const bool root = crnfrac::is_root();

  CLI::App app{"crnfrac: molecular dynamics of mode-I fracture in 2D continuous random networks"};
  app.set_version_flag("--version", crnfrac::kVersion);
  app.require_subcommand(0, 1);  // not (1): CLI11 would then hide the name of an unknown subcommand
  crnfrac::cli::add_lattice(app);
  crnfrac::cli::add_energy(app);
  crnfrac::cli::add_elastic(app);
  crnfrac::cli::add_griffith(app);
  crnfrac::cli::add_import(app);
  crnfrac::cli::add_export(app);
  crnfrac::cli::add_generate(app);
  crnfrac::cli::add_rings(app);
  crnfrac::cli::add_fracture(app);
  crnfrac::cli::add_bench(app);
  crnfrac::cli::add_resistance(app);
  crnfrac::cli::add_summary(app);

  int status = 0;
  try {
    app.parse(argc, argv);
    if (app.get_subcommands().empty()) throw CLI::RequiredError("A subcommand (see --help)");
  } catch (const CLI::Success& e) {  // --help, --version
    if (root) app.exit(e);
  } catch (const CLI::ParseError& e) {
    if (root) fmt::print(stderr, "crnfrac: error: {}\n", e.what());
    status = crnfrac::kInputErrorExit;
  } catch (const crnfrac::InputError& e) {
    if (root) fmt::print(stderr, "crnfrac: error: {}\n", e.what());
    status = crnfrac::kInputErrorExit;
  } catch (const std::exception& e) {
    fmt::print(stderr, "crnfrac: internal error on rank {}: {}\n", crnfrac::mpi_rank(), e.what());
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  crnfrac::petsc_finalize();  // no-op unless a subcommand started PETSc
  MPI_Finalize();
  return status;
}
