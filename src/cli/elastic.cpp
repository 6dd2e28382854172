#include <array>
#include <cmath>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/elastic.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/resistance.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac::cli {

namespace {

struct Field {
  const char* name;
  double ElasticConstants::*value;
};

constexpr std::array<Field, 11> kFields{{{"B", &ElasticConstants::B},
                                         {"mu", &ElasticConstants::mu},
                                         {"mu_simple", &ElasticConstants::mu_simple},
                                         {"C11", &ElasticConstants::C11},
                                         {"C22", &ElasticConstants::C22},
                                         {"C12", &ElasticConstants::C12},
                                         {"lambda", &ElasticConstants::lambda},
                                         {"density", &ElasticConstants::density},
                                         {"c_l", &ElasticConstants::c_l},
                                         {"c_t", &ElasticConstants::c_t},
                                         {"c_R", &ElasticConstants::c_R}}};

// "A1122" etc. (1-based, as in docs/statics.md) for A[i][j][k][l].
std::string component(int i, int j, int k, int l) { return fmt::format("A{}{}{}{}", i + 1, j + 1, k + 1, l + 1); }

}  // namespace

void add_elastic(CLI::App& app) {
  auto* cmd = app.add_subcommand("elastic", "2D elastic constants and wave speeds of a periodic sample (relaxed strains)");
  struct Options {
    std::string input;
    Model model;
    double strain = 1e-4;
    double strain_xx = 0.0, strain_yy = 0.0;
    bool json = false;
    std::string minimiser = "auto";
  };
  auto opt = std::make_shared<Options>();
  add_input_file(cmd, opt->input, "torus sample file (H5MD), periodic in x and y");
  add_model_options(cmd, opt->model);
  cmd->add_option("--strain", opt->strain, "amplitude of the +- strains (central differences)")->capture_default_str()->check(positive);
  auto* xx = cmd->add_option("--strain-xx", opt->strain_xx,
                             "pre-strain F0 = diag(1 + exx, 1 + eyy) of the torus as stored (either alone: the other "
                             "is 0), for the incremental moduli and the strained Rayleigh speed along x")->check(finite);
  auto* yy = cmd->add_option("--strain-yy", opt->strain_yy, "pre-strain along y (a fracture strip at Delta: Delta/W)")->check(finite);
  cmd->add_flag("--json", opt->json, "print a JSON record");
  cmd->add_option("--minimiser", opt->minimiser, "fire, newton (Newton-Krylov, PETSc), or auto (newton above 200000 atoms)")
      ->capture_default_str();
  cmd->callback([opt, xx, yy] {
    validate(opt->model);
    const Sample sample = read_sample(opt->input);
    if (!(sample.network.box.periodic[0] && sample.network.box.periodic[1]))
      throw InputError(opt->input + ": elastic constants need a sample periodic in x and y (make a torus, e.g. --periodic-y)");
    const Minimiser minimiser = parse_minimiser(opt->minimiser, "--minimiser");
    if (uses_newton(minimiser, sample.network.atom_count())) petsc_initialize();
    const ElasticConstants measured = measure_elastic(sample.network, opt->model, opt->strain, MPI_COMM_SELF, {}, minimiser);
    const bool honeycomb = made_by(sample.parameters, "honeycomb");
    const ElasticConstants closed = honeycomb_elastic(opt->model);
    const bool strained = xx->count() > 0 || yy->count() > 0;
    if (!(1.0 + opt->strain_xx > 0.0 && 1.0 + opt->strain_yy > 0.0))
      throw InputError(fmt::format("--strain-xx {} / --strain-yy {}: must be > -1", opt->strain_xx, opt->strain_yy));
    IncrementalModuli A;
    SurfaceWave wave;
    if (strained) {
      A = measure_incremental_moduli(sample.network, opt->model, {1.0 + opt->strain_xx, 0.0, 1.0 + opt->strain_yy});
      wave = surface_wave(A);
    }
    if (opt->json) {
      nlohmann::json record{{"atoms", sample.network.atom_count()}, {"strain", opt->strain}};
      for (const Field& f : kFields) {
        record[f.name] = measured.*f.value;
        if (honeycomb) {
          record["closed_form"][f.name] = closed.*f.value;
          record["relative_deviation"][f.name] = (measured.*f.value - closed.*f.value) / std::abs(closed.*f.value);
        }
      }
      if (strained) {
        nlohmann::json& s = record["strained"];
        s["strain_xx"] = opt->strain_xx;
        s["strain_yy"] = opt->strain_yy;
        for (int i = 0; i < 2; ++i)
          for (int j = 0; j < 2; ++j)
            for (int k = 0; k < 2; ++k)
              for (int l = 0; l < 2; ++l) s["A"][component(i, j, k, l)] = A.A[i][j][k][l];
        s["sigma"] = {{"xx", A.sigma[0][0]}, {"yy", A.sigma[1][1]}, {"xy", A.sigma[0][1]}};
        s["density"] = A.density;
        s["c_R"] = wave.c_R;
        s["c_limit"] = wave.c_limit;
        s["off_axis"] = wave.off_axis;
        s["c_R_over_unstrained"] = wave.c_R / measured.c_R;
      }
      print_json(record);
      return;
    }
    say("{}: {} atoms, strain {:g}\n", opt->input, sample.network.atom_count(), opt->strain);
    if (honeycomb) say("{:<10} {:>14} {:>14} {:>11}\n", "", "measured", "closed form", "rel. dev.");
    for (const Field& f : kFields) {
      if (honeycomb)
        say("{:<10} {:>14.8g} {:>14.8g} {:>11.2e}\n", f.name, measured.*f.value, closed.*f.value,
            (measured.*f.value - closed.*f.value) / std::abs(closed.*f.value));
      else
        say("{:<10} {:>14.8g}\n", f.name, measured.*f.value);
    }
    if (!strained) return;
    say("\npre-strain F0 = diag(1 + {:g}, 1 + {:g}) of the torus as stored; incremental moduli A_ijkl (current "
        "configuration, prestress included):\n", opt->strain_xx, opt->strain_yy);
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        say("  {} {:>13.8g}  {} {:>13.8g}  {} {:>13.8g}  {} {:>13.8g}\n", component(i, j, 0, 0), A.A[i][j][0][0],
            component(i, j, 0, 1), A.A[i][j][0][1], component(i, j, 1, 0), A.A[i][j][1][0], component(i, j, 1, 1),
            A.A[i][j][1][1]);
    say("sigma_xx {:.8g}, sigma_yy {:.8g}, sigma_xy {:.3g}; density {:.8g}\n", A.sigma[0][0], A.sigma[1][1],
        A.sigma[0][1], A.density);
    say("surface wave along x (free surface normal y): c_R_strained {:.8g} = {:.6f} c_R (unstrained {:.8g}); "
        "limiting speed {:.8g}; off-axis moduli {:.2e} of the largest (dropped)\n", wave.c_R, wave.c_R / measured.c_R,
        measured.c_R, wave.c_limit, wave.off_axis);
  });
}

}  // namespace crnfrac::cli
