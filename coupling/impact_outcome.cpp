#include "coupling/impact_outcome.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <regex>
#include <sstream>

#include "common/atomic_file.hpp"
#include "common/error.hpp"
#include "common/version.hpp"

namespace pulvis::coupling {

namespace fs = std::filesystem;

namespace {

constexpr const char* kMagic = "# pulvis impact outcome, format 1";
constexpr const char* kScalarHeader =
    "size_m,W_m_J_per_kg,repeat,seed,broken,largest_fraction,t10,parent_mass_kg,x_res_m,"
    "n_fragments";
constexpr const char* kFragmentHeader = "fragment_size_m,fragment_mass_kg";

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream s(line);
  while (std::getline(s, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

double parse_double(const std::string& file, const std::string& key, const std::string& text) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(v))
    throw InputError(file, key, text, "a finite number");
  return v;
}

long long parse_int(const std::string& file, const std::string& key, const std::string& text) {
  std::size_t used = 0;
  long long v = 0;
  try {
    v = std::stoll(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) throw InputError(file, key, text, "an integer");
  return v;
}

std::uint64_t parse_u64(const std::string& file, const std::string& key, const std::string& text) {
  std::size_t used = 0;
  unsigned long long v = 0;
  try {
    if (!text.empty() && text[0] != '-') v = std::stoull(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) throw InputError(file, key, text, "an unsigned integer");
  return v;
}

std::string trim_cr(std::string s) {
  if (!s.empty() && s.back() == '\r') s.pop_back();
  return s;
}

}  // namespace

void validate_outcome(const ImpactOutcome& o, const std::string& source) {
  auto bad = [&](const std::string& key, double v, const std::string& expected) {
    std::ostringstream s;
    s << std::setprecision(10) << v;
    throw InputError(source, key, s.str(), expected);
  };
  if (!(o.size_m > 0) || !std::isfinite(o.size_m)) bad("size_m", o.size_m, "a positive size");
  if (!(o.W_m_J_per_kg >= 0) || !std::isfinite(o.W_m_J_per_kg))
    bad("W_m_J_per_kg", o.W_m_J_per_kg, "an energy >= 0");
  if (!(o.largest_fraction >= 0 && o.largest_fraction <= 1))
    bad("largest_fraction", o.largest_fraction, "a fraction in [0, 1]");
  if (!(o.t10 >= 0 && o.t10 <= 1)) bad("t10", o.t10, "a fraction in [0, 1]");
  if (!(o.parent_mass_kg > 0)) bad("parent_mass_kg", o.parent_mass_kg, "a positive mass");
  if (!(o.x_res_m >= 0)) bad("x_res_m", o.x_res_m, "a size >= 0 (0 = unknown)");
  if (o.fragment_size_m.size() != o.fragment_mass_kg.size() || o.fragment_size_m.empty())
    bad("n_fragments", static_cast<double>(o.fragment_size_m.size()),
        "one or more fragments, as many sizes as masses");
  double total = 0;
  for (std::size_t k = 0; k < o.fragment_mass_kg.size(); ++k) {
    if (!(o.fragment_mass_kg[k] > 0)) bad("fragment_mass_kg", o.fragment_mass_kg[k], "> 0");
    // x_f = x (M_f/M_0)^(1/3) <= x: a fragment cannot exceed its parent (small rounding allowed).
    if (!(o.fragment_size_m[k] > 0) || o.fragment_size_m[k] > o.size_m * (1 + 1e-9))
      bad("fragment_size_m", o.fragment_size_m[k], "a size in (0, size_m]");
    total += o.fragment_mass_kg[k];
  }
  // Fragments partition the parent (union-find over all spheres), so masses add up exactly up
  // to the rounding of a sum of doubles.
  if (std::abs(total - o.parent_mass_kg) > 1e-6 * o.parent_mass_kg)
    bad("fragment_mass_kg (sum)", total, "the parent mass " + std::to_string(o.parent_mass_kg));
}

double resolution_m(const ImpactOutcome& o) {
  if (o.x_res_m > 0) return o.x_res_m;
  if (o.fragment_size_m.empty()) return o.size_m;
  return *std::min_element(o.fragment_size_m.begin(), o.fragment_size_m.end());
}

fs::path case_path(const fs::path& dir, std::size_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "case_%06zu.csv", index);
  return dir / "cases" / name;
}

void write_case(const fs::path& dir, std::size_t index, const ImpactOutcome& o) {
  validate_outcome(o, case_path(dir, index).string());
  ensure_directory(dir / "cases");
  write_file_atomically(case_path(dir, index), [&](std::ostream& out) {
    out << std::setprecision(17);
    out << kMagic << '\n'
        << "# case " << index << ", written by pulvis " << pulvis::version << '\n';
    out << kScalarHeader << '\n';
    out << o.size_m << ',' << o.W_m_J_per_kg << ',' << o.repeat << ',' << o.seed << ','
        << (o.broken ? 1 : 0) << ',' << o.largest_fraction << ',' << o.t10 << ','
        << o.parent_mass_kg << ',' << o.x_res_m << ',' << o.fragment_size_m.size() << '\n';
    out << kFragmentHeader << '\n';
    for (std::size_t k = 0; k < o.fragment_size_m.size(); ++k)
      out << o.fragment_size_m[k] << ',' << o.fragment_mass_kg[k] << '\n';
  });
}

ImpactOutcome read_case_file(const fs::path& file) {
  const std::string name = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(name, "cannot read the case file (missing or not readable)");
  std::string line;
  if (!std::getline(in, line) || trim_cr(line) != kMagic)
    throw InputError(
        name, std::string("not a pulvis impact outcome (first line must be '") + kMagic + "')");
  // Skip further comments, then the scalar header and row.
  do {
    if (!std::getline(in, line)) throw InputError(name, "truncated: no outcome header");
    line = trim_cr(line);
  } while (!line.empty() && line[0] == '#');
  if (line != kScalarHeader)
    throw InputError(name, "header", line, std::string("the columns ") + kScalarHeader);
  if (!std::getline(in, line)) throw InputError(name, "truncated: no outcome row");
  auto cells = split_csv(trim_cr(line));
  if (cells.size() != 10) throw InputError(name, "outcome row", line, "10 comma-separated values");
  ImpactOutcome o;
  o.size_m = parse_double(name, "size_m", cells[0]);
  o.W_m_J_per_kg = parse_double(name, "W_m_J_per_kg", cells[1]);
  o.repeat = static_cast<int>(parse_int(name, "repeat", cells[2]));
  o.seed = parse_u64(name, "seed", cells[3]);
  long long broken = parse_int(name, "broken", cells[4]);
  if (broken != 0 && broken != 1) throw InputError(name, "broken", cells[4], "0 or 1");
  o.broken = broken == 1;
  o.largest_fraction = parse_double(name, "largest_fraction", cells[5]);
  o.t10 = parse_double(name, "t10", cells[6]);
  o.parent_mass_kg = parse_double(name, "parent_mass_kg", cells[7]);
  o.x_res_m = parse_double(name, "x_res_m", cells[8]);
  long long n = parse_int(name, "n_fragments", cells[9]);
  if (n < 1) throw InputError(name, "n_fragments", cells[9], "at least 1");
  if (!std::getline(in, line) || trim_cr(line) != kFragmentHeader)
    throw InputError(name,
                     std::string("truncated or malformed: expected the header ") + kFragmentHeader);
  for (long long k = 0; k < n; ++k) {
    if (!std::getline(in, line))
      throw InputError(
          name, "truncated: " + std::to_string(k) + " of " + std::to_string(n) + " fragment rows");
    auto f = split_csv(trim_cr(line));
    if (f.size() != 2) throw InputError(name, "fragment row", line, "2 comma-separated values");
    o.fragment_size_m.push_back(parse_double(name, "fragment_size_m", f[0]));
    o.fragment_mass_kg.push_back(parse_double(name, "fragment_mass_kg", f[1]));
  }
  while (std::getline(in, line))
    if (!trim_cr(line).empty())
      throw InputError(name, "more fragment rows than n_fragments = " + std::to_string(n));
  validate_outcome(o, name);
  return o;
}

std::set<std::size_t> finished_cases(const fs::path& dir) {
  std::set<std::size_t> out;
  const fs::path cases = dir / "cases";
  std::error_code ec;
  if (!fs::is_directory(cases, ec)) return out;
  static const std::regex pattern(R"(case_(\d+)\.csv)");
  for (const auto& e : fs::directory_iterator(cases, ec)) {
    std::smatch m;
    const std::string fname = e.path().filename().string();
    if (e.is_regular_file() && std::regex_match(fname, m, pattern))
      out.insert(static_cast<std::size_t>(std::stoull(m[1].str())));
  }
  if (ec) throw RuntimeError("cannot list " + cases.string() + ": " + ec.message());
  return out;
}

std::map<std::size_t, ImpactOutcome> read_cases(const fs::path& dir) {
  std::map<std::size_t, ImpactOutcome> out;
  for (std::size_t i : finished_cases(dir)) out.emplace(i, read_case_file(case_path(dir, i)));
  return out;
}

void write_outcomes_table_csv(const fs::path& file, const std::vector<ImpactOutcome>& outcomes,
                              const std::string& provenance_comment) {
  write_file_atomically(file, [&](std::ostream& out) {
    std::istringstream prov(provenance_comment);
    std::string line;
    while (std::getline(prov, line)) out << "# " << line << '\n';
    out << std::setprecision(10);
    out << "size_um,W_m_J_per_kg,repeat,seed,broken,largest_fraction,t10,n_fragments\n";
    for (const auto& o : outcomes)
      out << o.size_m * 1e6 << ',' << o.W_m_J_per_kg << ',' << o.repeat << ',' << o.seed << ','
          << (o.broken ? 1 : 0) << ',' << o.largest_fraction << ',' << o.t10 << ','
          << o.fragment_size_m.size() << '\n';
  });
}

void write_outcomes_h5(H5File& f, const std::string& group,
                       const std::vector<ImpactOutcome>& outcomes) {
  std::vector<double> size, W, largest, t10, mass, xres, fsize, fmass;
  std::vector<std::int64_t> repeat, seed, broken, offset{0};
  for (const auto& o : outcomes) {
    size.push_back(o.size_m);
    W.push_back(o.W_m_J_per_kg);
    largest.push_back(o.largest_fraction);
    t10.push_back(o.t10);
    mass.push_back(o.parent_mass_kg);
    xres.push_back(o.x_res_m);
    repeat.push_back(o.repeat);
    seed.push_back(static_cast<std::int64_t>(o.seed));  // bit pattern kept; read back as uint64
    broken.push_back(o.broken ? 1 : 0);
    fsize.insert(fsize.end(), o.fragment_size_m.begin(), o.fragment_size_m.end());
    fmass.insert(fmass.end(), o.fragment_mass_kg.begin(), o.fragment_mass_kg.end());
    offset.push_back(static_cast<std::int64_t>(fsize.size()));
  }
  f.create_group(group);
  f.write(group + "/size_m", size);
  f.write(group + "/W_m_J_per_kg", W);
  f.write(group + "/repeat", repeat);
  f.write(group + "/seed", seed);
  f.write(group + "/broken", broken);
  f.write(group + "/largest_fraction", largest);
  f.write(group + "/t10", t10);
  f.write(group + "/parent_mass_kg", mass);
  f.write(group + "/x_res_m", xres);
  f.write(group + "/fragment_size_m", fsize);
  f.write(group + "/fragment_mass_kg", fmass);
  f.write(group + "/fragment_offset", offset);
}

std::vector<ImpactOutcome> read_outcomes_h5(const H5File& f, const std::string& group) {
  auto size = f.read_doubles(group + "/size_m");
  auto W = f.read_doubles(group + "/W_m_J_per_kg");
  auto repeat = f.read_int64(group + "/repeat");
  auto seed = f.read_int64(group + "/seed");
  auto broken = f.read_int64(group + "/broken");
  auto largest = f.read_doubles(group + "/largest_fraction");
  auto t10 = f.read_doubles(group + "/t10");
  auto mass = f.read_doubles(group + "/parent_mass_kg");
  auto xres = f.read_doubles(group + "/x_res_m");
  auto fsize = f.read_doubles(group + "/fragment_size_m");
  auto fmass = f.read_doubles(group + "/fragment_mass_kg");
  auto offset = f.read_int64(group + "/fragment_offset");
  const std::size_t n = size.size();
  if (W.size() != n || repeat.size() != n || seed.size() != n || broken.size() != n ||
      largest.size() != n || t10.size() != n || mass.size() != n || xres.size() != n ||
      offset.size() != n + 1 || fsize.size() != fmass.size() || offset.front() != 0 ||
      offset.back() != static_cast<std::int64_t>(fsize.size()))
    throw InputError(f.path(), group + ": outcome datasets of inconsistent lengths");
  std::vector<ImpactOutcome> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto& o = out[i];
    o.size_m = size[i];
    o.W_m_J_per_kg = W[i];
    o.repeat = static_cast<int>(repeat[i]);
    o.seed = static_cast<std::uint64_t>(seed[i]);
    o.broken = broken[i] != 0;
    o.largest_fraction = largest[i];
    o.t10 = t10[i];
    o.parent_mass_kg = mass[i];
    o.x_res_m = xres[i];
    if (offset[i + 1] < offset[i])
      throw InputError(f.path(), group + "/fragment_offset is not non-decreasing");
    o.fragment_size_m.assign(fsize.begin() + offset[i], fsize.begin() + offset[i + 1]);
    o.fragment_mass_kg.assign(fmass.begin() + offset[i], fmass.begin() + offset[i + 1]);
    validate_outcome(o, f.path() + ":" + group + "[" + std::to_string(i) + "]");
  }
  return out;
}

}  // namespace pulvis::coupling
