#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "common/atomic_file.hpp"
#include "common/h5_file.hpp"
#include "common/progress.hpp"
#include "common/toml_util.hpp"
#include "tests/test_tmp.hpp"

using namespace pulvis;
namespace fs = std::filesystem;

TEST_CASE("TOML errors name the file, the dotted key, the value and the expectation") {
  auto doc = parse_toml("[grid]\nratio = \"big\"\nclasses = 3\n", "mill.toml");
  auto grid = TomlTable::root(doc).table("grid");
  REQUIRE(grid.get_int("classes") == 3);
  try {
    (void)grid.get_double("ratio");
    FAIL("no throw");
  } catch (const InputError& e) {
    std::string m = e.what();
    CHECK(m.find("mill.toml") != std::string::npos);
    CHECK(m.find("grid.ratio") != std::string::npos);
    CHECK(m.find("\"big\"") != std::string::npos);
    CHECK(m.find("expected a number") != std::string::npos);
  }
  CHECK_THROWS_AS(grid.get_double("missing"), InputError);
  CHECK_THROWS_AS(TomlTable::root(doc).table("solver"), InputError);
  CHECK_THROWS_AS(grid.check_keys({"ratio"}), InputError);  // "classes" unknown here
  CHECK_THROWS_AS(parse_toml("[grid\n", "bad.toml"), InputError);
  CHECK_THROWS_AS(load_toml("/nonexistent/pulvis.toml"), InputError);
}

TEST_CASE("HDF5 round trip of datasets and attributes; bad files are input errors") {
  const fs::path p = pulvis::test::tmp_path("pulvis_test_common_roundtrip.h5");
  {
    auto f = H5File::create(p.string());
    f.write("grid/upper_um", std::vector<double>{1000, 707.1, 500}, {3});
    f.write("m", std::vector<double>{1, 2, 3, 4, 5, 6}, {2, 3});
    f.set_attr("/", "version", std::string("x.y"));
    f.set_attr("/", "f_mat", 0.25);
  }
  auto f = H5File::open_read(p.string());
  std::vector<std::size_t> dims;
  auto m = f.read_doubles("m", &dims);
  REQUIRE(dims == std::vector<std::size_t>{2, 3});
  CHECK(m[5] == 6.0);
  CHECK(f.read_doubles("grid/upper_um")[1] == 707.1);
  CHECK(f.attr_string("/", "version") == "x.y");
  CHECK(f.attr_double("/", "f_mat") == 0.25);
  CHECK_THROWS_AS(f.read_doubles("nope/nothing"), InputError);
  fs::remove(p);

  const fs::path junk = pulvis::test::tmp_path("pulvis_test_common_junk.h5");
  { std::ofstream(junk) << "not hdf5"; }
  CHECK_THROWS_AS(H5File::open_read(junk.string()), InputError);
  fs::remove(junk);
}

TEST_CASE("atomic write leaves no file when the writer fails") {
  const fs::path p = pulvis::test::tmp_path("pulvis_test_common_atomic.csv");
  fs::remove(p);
  CHECK_THROWS(write_file_atomically(p, [](std::ostream& o) {
    o << "half";
    throw RuntimeError("interrupted");
  }));
  CHECK_FALSE(fs::exists(p));
  write_file_atomically(p, [](std::ostream& o) { o << "whole\n"; });
  CHECK(fs::exists(p));
  fs::remove(p);
}

// 10 s after starting, a quarter done: 30 s left by the count; with the work fraction given,
// from it instead (3 of 4 cases done that were a tenth of the work: 90 s left, not 3.3 s).
TEST_CASE("progress ETA from the count or from the share of the work") {
  CHECK(pulvis::eta_seconds(1, 4, 10, -1) == Approx(30));
  CHECK(pulvis::eta_seconds(3, 4, 10, 0.1) == Approx(90));
  CHECK(pulvis::eta_seconds(3, 4, 10, -1) == Approx(10.0 / 3));
  CHECK(pulvis::eta_seconds(0, 4, 10, -1) == 0);
  CHECK(pulvis::eta_seconds(4, 4, 10, 1.0) == 0);
}
