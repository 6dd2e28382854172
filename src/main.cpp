// crnfrac: dynamic mode-I fracture of 2D continuous random networks. main only sets up MPI and
// dispatches to the subcommands in src/cli/; user errors exit with status 2 on every rank.
#include <mpi.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <iostream>
#include <new>
#include <system_error>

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
  } catch (const std::bad_alloc&) {
    fmt::print(stderr, "crnfrac: error: out of memory on rank {}: the input is too large for this machine\n",
               crnfrac::mpi_rank());
    // The other ranks may wait in a collective call for this one: only an abort ends them.
    if (crnfrac::mpi_size() > 1) MPI_Abort(MPI_COMM_WORLD, crnfrac::kInputErrorExit);
    status = crnfrac::kInputErrorExit;
  } catch (const std::system_error& e) {  // fmt::print into a full disk or a closed pipe
    fmt::print(stderr, "crnfrac: error: cannot write: {}\n", crnfrac::system_reason(e.code().value()));
    if (crnfrac::mpi_size() > 1) MPI_Abort(MPI_COMM_WORLD, crnfrac::kInputErrorExit);
    status = crnfrac::kInputErrorExit;
  } catch (const std::exception& e) {
    fmt::print(stderr, "crnfrac: internal error on rank {}: {}\n", crnfrac::mpi_rank(), e.what());
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  // Output lost on a full disk or a closed pipe is an error too, not a silent success.
  std::cout.flush();
  if (status == 0 && (!std::cout || std::fflush(stdout) != 0 || std::ferror(stdout))) {
    fmt::print(stderr, "crnfrac: error: cannot write to standard output: {}\n", crnfrac::system_reason(errno));
    status = crnfrac::kInputErrorExit;
  }
  crnfrac::petsc_finalize();  // no-op unless a subcommand started PETSc
  MPI_Finalize();
  return status;
}
