#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "common/error.hpp"
#include "common/h5_file.hpp"
#include "dem/snapshot.hpp"
#include "tests/test_tmp.hpp"

using namespace pulvis;
using namespace pulvis::dem;
namespace fs = std::filesystem;

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A minimal XML well-formedness check, independent of the writer: every element closes in order,
// attribute values are quoted, no stray '<' or '&' in text. Returns "" or the first problem.
std::string xml_problem(const std::string& x) {
  std::vector<std::string> stack;
  std::size_t i = 0;
  bool root_seen = false;
  while (i < x.size()) {
    if (x[i] != '<') {
      if (x[i] == '&') {
        auto semi = x.find(';', i);
        if (semi == std::string::npos || semi - i > 6) return "bare '&'";
      }
      if (stack.empty() && !std::isspace(static_cast<unsigned char>(x[i])))
        return "text outside the root element";
      ++i;
      continue;
    }
    const auto close = x.find('>', i);
    if (close == std::string::npos) return "unterminated tag";
    std::string tag = x.substr(i + 1, close - i - 1);
    i = close + 1;
    if (tag.empty()) return "empty tag";
    if (tag[0] == '?' || tag[0] == '!') continue;  // declaration, DOCTYPE
    if (tag.find('<') != std::string::npos) return "'<' inside a tag";
    if (tag[0] == '/') {
      const std::string name = tag.substr(1);
      if (stack.empty() || stack.back() != name) return "mismatched </" + name + ">";
      stack.pop_back();
      continue;
    }
    const bool self_closing = tag.back() == '/';
    if (self_closing) tag.pop_back();
    std::smatch m;
    static const std::regex element(
        R"re(^([A-Za-z_][\w.-]*)((\s+[A-Za-z_][\w.-]*="[^"<]*")*)\s*$)re");
    if (!std::regex_match(tag, m, element)) return "malformed tag <" + tag + ">";
    if (stack.empty()) {
      if (root_seen) return "two root elements";
      root_seen = true;
    }
    if (!self_closing) stack.push_back(m[1]);
  }
  if (!stack.empty()) return "unclosed <" + stack.back() + ">";
  return root_seen ? "" : "no root element";
}

SnapshotFrame make_frame(int n, double t) {
  SnapshotFrame f;
  f.time_s = t;
  for (int i = 0; i < n; ++i) {
    f.position_m.push_back({i * 1e-4, -i * 2e-4, t});
    f.velocity_m_s.push_back({1.0 * i, 0.5, -t});
    f.radius_m.push_back(1e-4 * (1 + 0.01 * i));
    f.fragment_id.push_back(i / 2);
  }
  for (int i = 0; i + 1 < n; i += 2) f.bonds.emplace_back(i, i + 1);
  return f;
}
}  // namespace

TEST_CASE("HDF5 snapshot round trip and an XDMF sidecar naming existing datasets") {
  const fs::path dir = pulvis::test::tmp_path("pulvis_test_snapshot_roundtrip");
  fs::remove_all(dir);
  SnapshotWriter w(dir, "impact");
  const SnapshotFrame f0 = make_frame(7, 0.0), f1 = make_frame(5, 2.5e-6);
  const fs::path p0 = w.write(0, f0);
  const fs::path p1 = w.write(1200, f1);
  CHECK(p1.filename() == "impact_001200.h5");
  CHECK(w.count() == 2);

  std::int64_t step = -1;
  const SnapshotFrame r = read_snapshot(p1, &step);
  CHECK(step == 1200);
  CHECK(r.time_s == f1.time_s);
  CHECK(r.position_m == f1.position_m);
  CHECK(r.velocity_m_s == f1.velocity_m_s);
  CHECK(r.radius_m == f1.radius_m);
  CHECK(r.fragment_id == f1.fragment_id);
  CHECK(r.bonds == f1.bonds);
  CHECK(read_snapshot(p0).bonds.size() == 3);

  const std::string xmf = slurp(w.xdmf_path());
  INFO(xmf);
  CHECK(xml_problem(xmf) == "");
  CHECK(xmf.find("TopologyType=\"Polyvertex\"") != std::string::npos);
  CHECK(xmf.find("CollectionType=\"Temporal\"") != std::string::npos);
  for (const char* a : {"Name=\"radius\"", "Name=\"velocity\"", "Name=\"fragment\""})
    CHECK(xmf.find(a) != std::string::npos);
  // Every "file:/dataset" reference resolves, with the dimensions the DataItem claims.
  const std::regex item(
      R"re(<DataItem Dimensions="([0-9 ]+)"[^>]*>([^:<]+):/([^<]+)</DataItem>)re");
  int refs = 0;
  for (auto it = std::sregex_iterator(xmf.begin(), xmf.end(), item); it != std::sregex_iterator();
       ++it, ++refs) {
    const fs::path file = dir / (*it)[2].str();
    REQUIRE(fs::exists(file));
    auto h = H5File::open_read(file.string());
    const std::string ds = (*it)[3];
    REQUIRE(h.exists(ds));
    std::vector<std::size_t> dims;
    (void)h.read_doubles(ds, &dims);
    std::ostringstream d;
    for (std::size_t k = 0; k < dims.size(); ++k) d << (k ? " " : "") << dims[k];
    CHECK(d.str() == (*it)[1].str());
  }
  CHECK(refs == 2 * 4);  // two steps × (position, radius, velocity, fragment)

  CHECK_THROWS_AS(w.write(1200, f1), std::invalid_argument);  // steps must increase
  SnapshotFrame bad = f1;
  bad.radius_m.pop_back();
  CHECK_THROWS_AS(w.write(2000, bad), std::invalid_argument);
  CHECK_THROWS_AS(read_snapshot(dir / "missing.h5"), InputError);
  fs::remove_all(dir);
}

TEST_CASE("Time series CSV: header with units, atomic rewrites, row checks") {
  const fs::path path = pulvis::test::tmp_path("pulvis_test_snapshot_energy.csv");
  fs::remove(path);
  {
    TimeSeriesCsv csv(path, TimeSeriesCsv::energy_columns(), std::chrono::seconds(0));
    csv.append({0, 1.5, 0, 0, 0, 0, 0, 120});
    csv.maybe_flush();  // interval 0: rewrites now
    CHECK(slurp(path) ==
          "time_s,kinetic_J,bond_elastic_J,contact_elastic_J,friction_work_J,damping_work_J,"
          "broken_bond_J,bonds_intact\n0,1.5,0,0,0,0,0,120\n");
    csv.append({1e-6, 1.25, 0.25, 0, 0, 0, 0, 119});
    CHECK_THROWS_AS(csv.append({1, 2}), std::invalid_argument);
  }  // the destructor writes the final file
  const std::string text = slurp(path);
  CHECK(text.find("1e-06,1.25,0.25,0,0,0,0,119\n") != std::string::npos);
  CHECK(std::count(text.begin(), text.end(), '\n') == 3);
  for (const auto& e : fs::directory_iterator(path.parent_path()))
    CHECK(e.path().string().find("pulvis_test_snapshot_energy.csv.tmp") == std::string::npos);
  fs::remove(path);
  CHECK_THROWS_AS(TimeSeriesCsv(path, {"time", "kinetic_J"}), std::invalid_argument);
}
