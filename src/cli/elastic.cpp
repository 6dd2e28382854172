#include <array>
#include <cmath>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "crnfrac/elastic.hpp"
#include "crnfrac/error.hpp"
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

}  // namespace

void add_elastic(CLI::App& app) {
  auto* cmd = app.add_subcommand("elastic", "2D elastic constants and wave speeds of a periodic sample (relaxed strains)");
  struct Options {
    std::string input;
    Model model;
    double strain = 1e-4;
    bool json = false;
  };
  auto opt = std::make_shared<Options>();
  add_input_file(cmd, opt->input, "torus sample file (H5MD), periodic in x and y");
  add_model_options(cmd, opt->model);
  cmd->add_option("--strain", opt->strain, "amplitude of the +- strains (central differences)")->capture_default_str();
  cmd->add_flag("--json", opt->json, "print a JSON record");
  cmd->callback([opt] {
    validate(opt->model);
    const Sample sample = read_sample(opt->input);
    if (!(sample.network.box.periodic[0] && sample.network.box.periodic[1]))
      throw InputError(opt->input + ": elastic constants need a sample periodic in x and y (make a torus, e.g. --periodic-y)");
    const ElasticConstants measured = measure_elastic(sample.network, opt->model, opt->strain);
    const bool honeycomb = made_by(sample.parameters, "honeycomb");
    const ElasticConstants closed = honeycomb_elastic(opt->model);
    if (opt->json) {
      nlohmann::json record{{"atoms", sample.network.atom_count()}, {"strain", opt->strain}};
      for (const Field& f : kFields) {
        record[f.name] = measured.*f.value;
        if (honeycomb) {
          record["closed_form"][f.name] = closed.*f.value;
          record["relative_deviation"][f.name] = (measured.*f.value - closed.*f.value) / std::abs(closed.*f.value);
        }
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
  });
}

}  // namespace crnfrac::cli
