#pragma once
// One registration function per subcommand, each in its own file under src/cli/.
#include <CLI/CLI.hpp>

namespace crnfrac::cli {

void add_lattice(CLI::App& app);
void add_energy(CLI::App& app);
void add_elastic(CLI::App& app);
void add_griffith(CLI::App& app);
void add_import(CLI::App& app);
void add_export(CLI::App& app);
void add_generate(CLI::App& app);
void add_rings(CLI::App& app);
void add_fracture(CLI::App& app);
void add_bench(CLI::App& app);
void add_resistance(CLI::App& app);
void add_summary(CLI::App& app);

}  // namespace crnfrac::cli
