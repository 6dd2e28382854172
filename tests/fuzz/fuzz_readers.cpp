// Seeded random-mutation fuzzing of crnfrac's file readers: sample files (read_sample), run
// files (read_run_record), fracture and generate decks (read_fracture_config, read_crn_deck) and
// LAMMPS data files (read_lammps_data). Each case mutates a valid file and reads it; the reader
// must return or throw InputError. Any other exception is a failure (reported, the input kept as
// fuzz_fail_*); a crash or a case running past 10 s (a hang) kills the run with the case named.
// HDF5 files are mutated through the HDF5 API (objects deleted, replaced by other shapes, types,
// groups or huge unallocated extents, values set to NaN, infinity, negative or huge numbers),
// since HDF5 itself is not hardened against corrupt metadata; text files byte by byte and token
// by token. Usage: fuzz_readers CASES SAMPLE.h5 RUN.h5 FRACTURE.toml CRN.toml DATA.data [SEED]
#include <hdf5.h>
#include <mpi.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <csignal>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "crnfrac/crn.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/fracture.hpp"
#include "crnfrac/h5.hpp"
#include "crnfrac/lammps_data.hpp"
#include "crnfrac/run_io.hpp"
#include "crnfrac/sample_io.hpp"

namespace {

using Rng = std::mt19937_64;

// For the signal handlers: which case is running.
volatile std::sig_atomic_t g_case = -1;
const char* volatile g_reader = "";

void write_text(const char* text) { [[maybe_unused]] auto n = ::write(2, text, std::char_traits<char>::length(text)); }

void on_fatal(int signal) {
  char number[24];
  int k = sizeof number - 1;
  number[k] = '\0';
  long v = g_case;
  do number[--k] = static_cast<char>('0' + v % 10); while ((v /= 10) > 0 && k > 0);
  write_text(signal == SIGALRM ? "\nFAIL: hang (over 10 s) in reader " : "\nFAIL: crash (signal) in reader ");
  write_text(g_reader);
  write_text(", case ");
  write_text(number + k);
  write_text(" (its input is fuzz_case.*)\n");
  std::signal(signal == SIGALRM ? SIGABRT : signal, SIG_DFL);
  std::raise(signal == SIGALRM ? SIGABRT : signal);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void spill(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

// Values that readers must survive wherever a number or a word may stand.
const std::array<const char*, 28> kTokens{
    "nan", "inf", "-inf", "1e308", "-1e308", "-1", "0", "1e-320", "9223372036854775807", "9223372036854775808",
    "-9223372036854775809", "4294967320", "2147483648", "3e9", "1e18", "\"text\"", "[", "]", "=", "\n", "#", "true",
    "0x7fffffff", "Atoms", "Bonds", "1 1 1 2", "[section]", "-0"};
const std::array<double, 12> kNumbers{NAN, INFINITY, -INFINITY, 1e308, -1e308, -1.0, 0.0, 1e-320, 9.3e18, 4294967320.0, 0.5, 3.0};

std::size_t pick(Rng& rng, std::size_t n) { return n ? rng() % n : 0; }

std::string mutate_text(std::string text, Rng& rng) {
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    const std::size_t at = pick(rng, text.size() + 1);
    auto line_start = [&](std::size_t p) { const auto s = text.rfind('\n', p ? p - 1 : 0); return s == std::string::npos ? 0 : s + 1; };
    switch (rng() % 8) {
      case 0: if (!text.empty()) text[pick(rng, text.size())] = static_cast<char>(rng() % 256); break;
      case 1: text.erase(std::min(at, text.size()), 1 + rng() % 20); break;
      case 2: text.insert(std::min(at, text.size()), kTokens[pick(rng, kTokens.size())]); break;
      case 3: {  // a number replaced by an extreme one
        const auto digit = text.find_first_of("0123456789", at);
        if (digit == std::string::npos) break;
        const auto end = text.find_first_not_of("0123456789.e+-", digit);
        text.replace(digit, (end == std::string::npos ? text.size() : end) - digit, kTokens[pick(rng, 15)]);
        break;
      }
      case 4: {  // a line duplicated
        const std::size_t s = line_start(std::min(at, text.size())), end = text.find('\n', s);
        text.insert(s, text.substr(s, end == std::string::npos ? std::string::npos : end - s + 1));
        break;
      }
      case 5: {  // a line deleted
        const std::size_t s = line_start(std::min(at, text.size())), end = text.find('\n', s);
        text.erase(s, end == std::string::npos ? std::string::npos : end - s + 1);
        break;
      }
      case 6: text.resize(std::min(at, text.size())); break;  // truncated
      default: text.insert(std::min(at, text.size()), text.substr(pick(rng, text.size() + 1), rng() % 40)); break;
    }
  }
  return text;
}

// HDF5 mutations of one object of a file opened read-write.
void delete_object(hid_t file, const std::string& name) {
  if (crnfrac::h5::exists(file, name)) H5Ldelete(file, name.c_str(), H5P_DEFAULT);
}

hid_t intermediate_groups() {
  const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  return lcpl;
}

void replace_with_dataset(hid_t file, const std::string& name, Rng& rng) {
  delete_object(file, name);
  const int rank = static_cast<int>(rng() % 4);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank)), max(dims.size(), H5S_UNLIMITED), chunk(dims.size(), 1);
  const bool huge = rank > 0 && rng() % 4 == 0;  // unallocated storage that claims terabytes
  std::size_t count = 1;
  for (auto& d : dims) count *= (d = rng() % 6);
  if (huge) dims[0] = hsize_t{1} << 40, count = 0;
  const hid_t space = H5Screate_simple(rank, dims.data(), huge ? max.data() : nullptr);
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  if (huge) H5Pset_chunk(dcpl, rank, chunk.data());
  const hid_t types[5] = {H5T_NATIVE_DOUBLE, H5T_NATIVE_INT32, H5T_NATIVE_INT8, H5T_NATIVE_UINT64, H5T_NATIVE_INT64};
  const hid_t type = types[pick(rng, 5)];
  const hid_t lcpl = intermediate_groups();
  const hid_t set = H5Dcreate2(file, name.c_str(), type, space, lcpl, dcpl, H5P_DEFAULT);
  if (set >= 0 && count > 0) {
    std::vector<double> values(count);
    for (auto& v : values) v = rng() % 2 ? kNumbers[pick(rng, kNumbers.size())] : static_cast<double>(rng() % 7) - 1.0;
    H5Dwrite(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
  }
  if (set >= 0) H5Dclose(set);
  H5Pclose(lcpl);
  H5Pclose(dcpl);
  H5Sclose(space);
}

void poke_values(hid_t file, const std::string& name, Rng& rng) {
  if (!crnfrac::h5::exists(file, name)) return;
  const hid_t set = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  if (set < 0) return;
  const hid_t space = H5Dget_space(set);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n > 0 && n < (1 << 22)) {
    std::vector<double> values(static_cast<std::size_t>(n));
    if (H5Dread(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0) {
      const int k = 1 + static_cast<int>(rng() % 3);
      for (int i = 0; i < k; ++i) {
        double& v = values[pick(rng, values.size())];
        v = rng() % 2 ? kNumbers[pick(rng, kNumbers.size())] : v + static_cast<double>(rng() % 2001) - 1000.0;
      }
      H5Dwrite(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    }
  }
  H5Sclose(space);
  H5Dclose(set);
}

void replace_attribute(hid_t file, const std::string& name, Rng& rng) {
  const auto slash = name.rfind('/');
  const std::string object = name.substr(0, std::max<std::size_t>(slash, 1)), attribute = name.substr(slash + 1);
  if (!crnfrac::h5::exists(file, object)) return;
  const hid_t target = H5Oopen(file, object.c_str(), H5P_DEFAULT);
  if (target < 0) return;
  if (H5Aexists(target, attribute.c_str()) > 0) H5Adelete(target, attribute.c_str());
  if (rng() % 4) {
    hid_t type = H5Tcopy(H5T_C_S1);
    const char* words[] = {"periodic", "none", "", "honeycomb", "www", "periodic\0x"};
    const hsize_t count = rng() % 4;
    const std::size_t width = 1 + rng() % 12;
    H5Tset_size(type, width);
    std::string packed(width * count, '\0');
    for (hsize_t i = 0; i < count; ++i) {
      const std::string word = words[pick(rng, 6)];
      packed.replace(i * width, std::min(width, word.size()), word.substr(0, width));
    }
    const hid_t space = rng() % 2 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &count, nullptr);
    const hid_t a = H5Acreate2(target, attribute.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
    if (a >= 0 && !packed.empty()) H5Awrite(a, type, packed.data());
    if (a >= 0) H5Aclose(a);
    H5Sclose(space);
    H5Tclose(type);
  } else {
    const double v = kNumbers[pick(rng, kNumbers.size())];
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(target, attribute.c_str(), rng() % 2 ? H5T_NATIVE_DOUBLE : H5T_NATIVE_INT64, space, H5P_DEFAULT, H5P_DEFAULT);
    if (a >= 0) H5Awrite(a, H5T_NATIVE_DOUBLE, &v);
    if (a >= 0) H5Aclose(a);
    H5Sclose(space);
  }
  H5Oclose(target);
}

void mutate_h5(const std::string& path, const std::vector<std::string>& datasets, const std::vector<std::string>& attributes,
               Rng& rng) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (file < 0) return;
  const int edits = 1 + static_cast<int>(rng() % 3);
  for (int e = 0; e < edits; ++e) {
    const std::string& name = datasets[pick(rng, datasets.size())];
    switch (rng() % 6) {
      case 0: delete_object(file, name); break;
      case 1: replace_with_dataset(file, name, rng); break;
      case 2: {
        delete_object(file, name);
        const hid_t lcpl = intermediate_groups();
        const hid_t g = H5Gcreate2(file, name.c_str(), lcpl, H5P_DEFAULT, H5P_DEFAULT);
        if (g >= 0) H5Gclose(g);
        H5Pclose(lcpl);
        break;
      }
      case 3: replace_attribute(file, attributes[pick(rng, attributes.size())], rng); break;
      default: poke_values(file, name, rng); break;
    }
  }
  H5Fclose(file);
}

struct Reader {
  const char* name;
  std::function<std::string(Rng&, const std::string& base)> mutate;  // writes the case's input, returns its path
  std::function<void(const std::string& path)> read;
};

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  if (argc < 7) {
    std::fprintf(stderr, "usage: fuzz_readers CASES SAMPLE.h5 RUN.h5 FRACTURE.toml CRN.toml DATA.data [SEED]\n");
    return 2;
  }
  const int cases = std::stoi(argv[1]);
  const std::uint64_t seed = argc > 7 ? std::stoull(argv[7]) : 1;
  crnfrac::h5::quiet_errors();
  for (int s : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT, SIGALRM}) std::signal(s, on_fatal);

  const std::vector<std::string> sample_sets{"/particles/network/position", "/particles/network/box/edges",
                                             "/particles/network/grip", "/connectivity/bonds", "/h5md",
                                             "/particles/network/box", "/parameters"};
  const std::vector<std::string> sample_attributes{"/particles/network/box/boundary", "/parameters/generator",
                                                   "/parameters/a", "/parameters/B"};
  const std::vector<std::string> run_sets{"/particles/reference/position", "/particles/reference/box/edges",
                                          "/particles/reference/grip", "/connectivity/bonds", "/connectivity/break_time",
                                          "/connectivity/seed", "/particles/network/position/time",
                                          "/particles/network/position/value", "/observables/resistance/value",
                                          "/observables/resistance/time", "/parameters"};
  const std::vector<std::string> run_attributes{"/particles/reference/box/boundary", "/parameters/a",
                                                "/parameters/break_ratio", "/observables/resistance/grid_nx",
                                                "/observables/resistance/intact_resistance"};
  auto h5_case = [](const std::vector<std::string>& sets, const std::vector<std::string>& attributes) {
    return [&sets, &attributes](Rng& rng, const std::string& base) {
      const std::string path = "fuzz_case.h5";
      std::filesystem::copy_file(base, path, std::filesystem::copy_options::overwrite_existing);
      mutate_h5(path, sets, attributes, rng);
      return path;
    };
  };
  auto text_case = [](const char* extension) {
    return [extension](Rng& rng, const std::string& base) {
      const std::string path = std::string("fuzz_case.") + extension;
      spill(path, mutate_text(slurp(base), rng));
      return path;
    };
  };
  const std::vector<std::pair<Reader, std::string>> readers{
      {{"sample", h5_case(sample_sets, sample_attributes), [](const std::string& p) { crnfrac::read_sample(p); }}, argv[2]},
      {{"run file", h5_case(run_sets, run_attributes), [](const std::string& p) { crnfrac::read_run_record(p); }}, argv[3]},
      {{"fracture deck", text_case("toml"), [](const std::string& p) { crnfrac::read_fracture_config(p, {}); }}, argv[4]},
      {{"generate deck", text_case("toml"),
        [](const std::string& p) {
          crnfrac::CrnOptions options;
          crnfrac::Model model;
          crnfrac::read_crn_deck(p, options, model);
          crnfrac::validate(options, model);
        }},
       argv[5]},
      {{"LAMMPS data", text_case("data"), [](const std::string& p) { crnfrac::read_lammps_data(p); }}, argv[6]},
  };

  int failures = 0;
  for (const auto& [reader, base] : readers) {
    g_reader = reader.name;
    Rng rng(seed);
    int refused = 0;
    const auto start = std::chrono::steady_clock::now();
    for (int c = 0; c < cases; ++c) {
      g_case = c;
      const std::string path = reader.mutate(rng, base);
      alarm(10);
      try {
        reader.read(path);
      } catch (const crnfrac::InputError& e) {
        ++refused;
        if (std::string_view(e.what()).find('\n') != std::string_view::npos) {
          std::fprintf(stderr, "FAIL: %s, case %d: the error is not one line: %s\n", reader.name, c, e.what());
          ++failures;
        }
      } catch (const std::exception& e) {
        std::fprintf(stderr, "FAIL: %s, case %d: %s is not an InputError: %s\n", reader.name, c,
                     typeid(e).name(), e.what());
        std::filesystem::copy_file(path, "fuzz_fail_" + std::to_string(failures) + "_" + path,
                                   std::filesystem::copy_options::overwrite_existing);
        ++failures;
      }
      alarm(0);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%-14s %d mutated inputs: %d refused with one-line errors, %d read; %.2f s\n", reader.name, cases,
                refused, cases - refused, seconds);
  }
  MPI_Finalize();
  if (failures) std::printf("%d failures\n", failures);
  return failures ? 1 : 0;
}
