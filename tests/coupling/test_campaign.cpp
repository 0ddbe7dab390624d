// Campaign bookkeeping with an injected fake case runner: enumeration, seeds, folder record and
// hash check, per-case persistence, resume, thread and rank splits. The fake runner makes each
// outcome a pure function of the case, so "same result" has an exact truth: the outcome the
// runner gives for that case, whatever order, thread or process ran it.
#include <atomic>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include "common/error.hpp"
#include "coupling/campaign.hpp"
#include "tests/test_tmp.hpp"

using namespace pulvis::coupling;
namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) {
  // This process's private scratch directory: concurrent test processes never share it.
  fs::path d = pulvis::test::tmp_path("campaign_" + name);
  fs::remove_all(d);
  return d;
}

CampaignGrid small_grid() {
  CampaignGrid g;
  g.sizes_m = {2e-3, 1e-3, 0.5e-3};
  g.W_m_J_per_kg = {50, 200};
  g.repeats = 4;
  g.packings = 3;
  g.seed = 42;
  return g;
}

// Outcome as a pure function of the case: broken when a seed-derived uniform falls below the
// Vogel-Peukert probability with f = 1e3 kg/(J m), xW_min = 0.02 J m/kg; broken parents split in
// three fragments whose masses depend on the seed.
ImpactOutcome fake_outcome(const CampaignCase& c) {
  ImpactOutcome o;
  o.size_m = c.size_m;
  o.W_m_J_per_kg = c.W_m_J_per_kg;
  o.repeat = c.repeat;
  o.seed = c.seed;
  o.parent_mass_kg = 1e-6;
  const double u = static_cast<double>(splitmix64(c.seed) >> 11) * 0x1.0p-53;
  const double P = 1 - std::exp(-1e3 * c.size_m * std::max(0.0, c.W_m_J_per_kg - 0.02 / c.size_m));
  o.broken = u < P;
  std::vector<double> m = {1e-6};
  if (o.broken) {
    const double a = 0.3 + 0.2 * u, b = 0.25 * (1 - a);
    m = {a * 1e-6, (1 - a - b) * 1e-6, b * 1e-6};
  }
  double largest = 0;
  for (double mf : m) {
    o.fragment_mass_kg.push_back(mf);
    o.fragment_size_m.push_back(c.size_m * std::cbrt(mf / o.parent_mass_kg));
    largest = std::max(largest, mf / o.parent_mass_kg);
  }
  o.largest_fraction = largest;
  o.t10 = 0;
  o.x_res_m = c.size_m / 20;
  return o;
}

void require_same(const ImpactOutcome& a, const ImpactOutcome& b) {
  // Case files keep 17 significant digits, so a round trip is exact.
  REQUIRE(a.size_m == b.size_m);
  REQUIRE(a.W_m_J_per_kg == b.W_m_J_per_kg);
  REQUIRE(a.repeat == b.repeat);
  REQUIRE(a.seed == b.seed);
  REQUIRE(a.broken == b.broken);
  REQUIRE(a.largest_fraction == b.largest_fraction);
  REQUIRE(a.fragment_mass_kg == b.fragment_mass_kg);
  REQUIRE(a.fragment_size_m == b.fragment_size_m);
}

CampaignRecord record_of(const std::string& canonical) {
  CampaignRecord r;
  r.config_file = "test.toml";
  r.config_text = "# text\n" + canonical;
  r.canonical = canonical;
  r.hash = fnv1a64_hex(canonical);
  return r;
}

}  // namespace

TEST_CASE("splitmix64 and FNV-1a match their published reference values") {
  // SplitMix64 reference generator (Vigna, prng.di.unimi.it/splitmix64.c) from state 0: the
  // first two outputs. splitmix64(x) is one step from state x.
  CHECK(splitmix64(0) == 0xe220a8397b1dcdafULL);
  CHECK(splitmix64(0x9e3779b97f4a7c15ULL) == 0x6e789e6aa1b965f4ULL);
  // FNV-1a 64 test vectors (Fowler-Noll-Vo reference): "" and "a".
  CHECK(fnv1a64_hex("") == "cbf29ce484222325");
  CHECK(fnv1a64_hex("a") == "af63dc4c8601ec8c");
}

TEST_CASE("campaign cases: index order, cell coordinates, seeds and packings") {
  const CampaignGrid g = small_grid();
  REQUIRE(case_count(g) == 3 * 2 * 4);
  const auto cases = enumerate_cases(g);
  std::set<std::uint64_t> seeds;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto& c = cases[i];
    CHECK(c.index == i);
    CHECK(i == (static_cast<std::size_t>(c.size_index) * 2 + c.energy_index) * 4 + c.repeat);
    CHECK(c.size_m == g.sizes_m[c.size_index]);
    CHECK(c.W_m_J_per_kg == g.W_m_J_per_kg[c.energy_index]);
    CHECK(c.seed == case_seed(42, c.size_index, c.energy_index, c.repeat));
    CHECK(c.packing == c.repeat % 3);
    CHECK(c.packing_seed == packing_seed(42, c.packing));
    seeds.insert(c.seed);
  }
  CHECK(seeds.size() == cases.size());  // every impact gets its own orientation
  // A case's seed depends on its indices only: a longer energy list leaves earlier cells alone.
  CampaignGrid longer = g;
  longer.W_m_J_per_kg.push_back(800);
  const auto c = campaign_case(longer, (1 * 3 + 1) * 4 + 2);
  CHECK(c.size_index == 1);
  CHECK(c.energy_index == 1);
  CHECK(c.seed == campaign_case(g, (1 * 2 + 1) * 4 + 2).seed);
  // Another campaign seed changes every case seed and packing seed.
  CampaignGrid other = g;
  other.seed = 43;
  for (std::size_t i = 0; i < case_count(g); ++i)
    CHECK(campaign_case(other, i).seed != cases[i].seed);
  CHECK(packing_seed(42, 0) != packing_seed(43, 0));
  CHECK(packing_seed(42, 0) != packing_seed(42, 1));
  CHECK_THROWS_AS(campaign_case(g, case_count(g)), std::out_of_range);
}

TEST_CASE("campaign grid validation: empty lists, repeats < 1, duplicates -> InputError") {
  CampaignGrid g = small_grid();
  CHECK_NOTHROW(validate(g, "x.toml"));
  auto bad = [](CampaignGrid h) { CHECK_THROWS_AS(validate(h, "x.toml"), pulvis::InputError); };
  g = small_grid();
  g.W_m_J_per_kg.clear();
  bad(g);
  g = small_grid();
  g.sizes_m.clear();
  bad(g);
  g = small_grid();
  g.repeats = 0;
  bad(g);
  g = small_grid();
  g.packings = 0;
  bad(g);
  g = small_grid();
  g.sizes_m.push_back(1e-3);
  bad(g);
  g = small_grid();
  g.W_m_J_per_kg[0] = -1;
  bad(g);
}

TEST_CASE("campaign folder record: same hash resumes, another config is refused") {
  const fs::path dir = fresh_dir("record");
  const auto rec = record_of("seed = 1\nrepeats = 2\n");
  CHECK_FALSE(prepare_campaign_dir(dir, rec));
  REQUIRE(fs::exists(dir / "campaign.toml"));
  const CampaignRecord back = read_campaign_record(dir);
  CHECK(back.hash == rec.hash);
  CHECK(back.config_text == rec.config_text);  // the text is kept verbatim (TOML-escaped)
  CHECK(back.canonical == rec.canonical);
  CHECK(prepare_campaign_dir(dir, rec));
  const auto changed = record_of("seed = 1\nrepeats = 3\n");
  try {
    prepare_campaign_dir(dir, changed);
    FAIL("a changed config was accepted");
  } catch (const pulvis::InputError& e) {
    const std::string msg = e.what();
    CHECK(msg.find(dir.string()) != std::string::npos);
    CHECK(msg.find("different configuration") != std::string::npos);
    CHECK(msg.find("repeats = 3") != std::string::npos);  // says what changed
  }
  // Case files without a record cannot be checked: refused too.
  const fs::path orphan = fresh_dir("orphan");
  const CampaignGrid g = small_grid();
  write_case(orphan, 0, fake_outcome(campaign_case(g, 0)));
  CHECK_THROWS_AS(prepare_campaign_dir(orphan, rec), pulvis::InputError);
}

TEST_CASE("campaign run: killed (max-cases) and resumed gives the uninterrupted outcomes") {
  const CampaignGrid g = small_grid();
  const fs::path full = fresh_dir("resume_full"), part = fresh_dir("resume_part");
  std::atomic<int> calls{0};
  CaseRunner runner = [&](const CampaignCase& c) {
    ++calls;
    return fake_outcome(c);
  };
  CampaignRunOptions opt;
  opt.progress = false;
  const auto r_full = run_campaign_cases(g, full, runner, opt);
  CHECK(r_full.ran == case_count(g));
  CHECK(r_full.remaining == 0);
  const auto ref = collect_outcomes(g, full);

  // Stop after 7 cases, as if killed; then delete two saved files (cases lost mid-write leave
  // no file, since writes are atomic), and resume.
  opt.max_new_cases = 7;
  calls = 0;
  const auto r1 = run_campaign_cases(g, part, runner, opt);
  CHECK(r1.ran == 7);
  CHECK(r1.remaining == case_count(g) - 7);
  CHECK(calls == 7);
  CHECK(finished_cases(part).size() == 7);
  CHECK_THROWS_AS(collect_outcomes(g, part), pulvis::InputError);  // incomplete: refused
  const std::set<std::size_t> saved = finished_cases(part);
  REQUIRE(fs::remove(case_path(part, *saved.begin())));
  REQUIRE(fs::remove(case_path(part, *std::next(saved.begin(), 5))));
  opt.max_new_cases = -1;
  opt.threads = 2;
  calls = 0;
  const auto r2 = run_campaign_cases(g, part, runner, opt);
  CHECK(r2.already_done == 5);
  CHECK(r2.ran == case_count(g) - 5);
  CHECK(calls == static_cast<int>(case_count(g) - 5));  // saved cases are not run again
  const auto got = collect_outcomes(g, part);
  REQUIRE(got.size() == ref.size());
  for (std::size_t i = 0; i < ref.size(); ++i) require_same(got[i], ref[i]);
  for (std::size_t i = 0; i < ref.size(); ++i)
    require_same(got[i], fake_outcome(campaign_case(g, i)));
  // A third run has nothing to do.
  calls = 0;
  CHECK(run_campaign_cases(g, part, runner, opt).ran == 0);
  CHECK(calls == 0);
}

// Cases start largest agglomerate first (their cost grows ~ size³), so the last to start are
// the cheapest and the threads finish together; within a size, in index order. The grid lists
// its sizes smallest first, so index order alone would fail this.
TEST_CASE("campaign run: cases start largest size first, then in index order") {
  CampaignGrid g = small_grid();
  g.sizes_m = {0.5e-3, 2e-3, 1e-3};
  const fs::path dir = fresh_dir("order");
  std::vector<std::size_t> started;
  CaseRunner runner = [&](const CampaignCase& c) {
    started.push_back(c.index);  // one thread: no race
    return fake_outcome(c);
  };
  CampaignRunOptions opt;
  opt.progress = false;
  run_campaign_cases(g, dir, runner, opt);
  REQUIRE(started.size() == case_count(g));
  for (std::size_t k = 1; k < started.size(); ++k) {
    const CampaignCase a = campaign_case(g, started[k - 1]), b = campaign_case(g, started[k]);
    CHECK(a.size_m >= b.size_m);
    if (a.size_m == b.size_m) CHECK(a.index < b.index);
  }
  CHECK(campaign_case(g, started.front()).size_m == 2e-3);
}

TEST_CASE("campaign run: two ranks into one folder give the one-process outcomes") {
  const CampaignGrid g = small_grid();
  const fs::path dir = fresh_dir("ranks");
  CaseRunner runner = [](const CampaignCase& c) { return fake_outcome(c); };
  std::set<std::size_t> seen[2];
  for (int rank = 0; rank < 2; ++rank) {
    CampaignRunOptions opt;
    opt.progress = false;
    opt.rank = rank;
    opt.ranks = 2;
    CaseRunner spy = [&, rank](const CampaignCase& c) {
      seen[rank].insert(c.index);
      return runner(c);
    };
    const auto rep = run_campaign_cases(g, dir, spy, opt);
    CHECK(rep.mine == case_count(g) / 2);
  }
  for (int rank = 0; rank < 2; ++rank)
    for (std::size_t i : seen[rank]) CHECK(static_cast<int>(i % 2) == rank);
  const auto got = collect_outcomes(g, dir);
  for (std::size_t i = 0; i < got.size(); ++i)
    require_same(got[i], fake_outcome(campaign_case(g, i)));
}

TEST_CASE("campaign run: a failing case stops the run, keeps saved cases, rethrows") {
  const CampaignGrid g = small_grid();
  const fs::path dir = fresh_dir("failure");
  CaseRunner runner = [](const CampaignCase& c) {
    if (c.index == 3) throw pulvis::RuntimeError("case 3 exploded");
    return fake_outcome(c);
  };
  CampaignRunOptions opt;
  opt.progress = false;
  CHECK_THROWS_WITH(run_campaign_cases(g, dir, runner, opt), Catch::Contains("case 3 exploded"));
  const auto done = finished_cases(dir);
  CHECK(done.count(3) == 0);
  CHECK(done.count(0) == 1);  // one thread runs in index order: 0..2 finished before 3
  CHECK(done.count(2) == 1);
}

TEST_CASE("collect_outcomes refuses a case file of another campaign") {
  const CampaignGrid g = small_grid();
  const fs::path dir = fresh_dir("foreign");
  CampaignRunOptions opt;
  opt.progress = false;
  run_campaign_cases(
      g, dir, [](const CampaignCase& c) { return fake_outcome(c); }, opt);
  CampaignCase wrong = campaign_case(g, 4);
  wrong.seed ^= 1;
  write_case(dir, 4, fake_outcome(wrong));
  CHECK_THROWS_WITH(collect_outcomes(g, dir), Catch::Contains("case_000004.csv"));
}
