#!/usr/bin/env bash
# calibrate_breakage impact: outputs and their format, reproducibility (same seed and threads ->
# identical summary.json apart from timings), and bad input -> one stderr line, exit code 2,
# nothing written. Uses a lattice agglomerate file so it does not depend on the packing generator.
set -u
BIN="$1/calibrate_breakage"
SRC="$2"
T=$(mktemp -d "${TMPDIR:-/tmp}/pulvis_impact_cli.XXXXXX")
trap 'rm -rf "$T"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

. "$SRC/tests/apps/lib/fixtures.sh"
fcc_agglomerate_csv "$T/agg.csv"
sed 's/,radius_m$/,r_m/; s/,[^,]*$//' "$T/agg.csv" > "$T/agg_nocol.csv"

scene() {  # scene FILE [extra material line] [dt_safety]
  cat > "$1" <<TOML
$(material_table impact "${3:-}")
$2
[agglomerate]
packing = "${5:-agg.csv}"
[impact]
target = "${6:-plane}"
speed_m_s = 30
orientation_seed = 7
[run]
dt_safety = ${4:-0.5}
end_time_s = 1.5e-4
threads = 2
TOML
}

scene "$T/ok.toml" ""
"$BIN" impact "$T/ok.toml" --out "$T/run1" --quiet > "$T/out1.txt" 2> "$T/err1.txt" || fail "run 1: $(cat "$T/err1.txt")"
"$BIN" impact "$T/ok.toml" --out "$T/run2" --quiet --no-snapshots > /dev/null 2>&1 || fail "run 2"
for f in summary.json fragments.csv energy.csv snapshots/impact.xmf; do
  [ -s "$T/run1/$f" ] || fail "missing $f"
done
[ "$(head -1 "$T/run1/fragments.csv")" = "fragment,spheres,mass_kg,size_um" ] || fail "fragments.csv header"
grep -q "J/kg" "$T/out1.txt" || fail "printed numbers carry units"
/usr/bin/python3 - "$T/run1/summary.json" "$T/run2/summary.json" <<'PY' || fail "summary.json differs between identical runs"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for k in ("bonds_initial", "bonds_broken", "largest_fragment_fraction", "t10", "W_m_J_per_kg",
          "steps", "dt_s", "wall_s", "particle_steps_per_s", "energy_balance_error", "spheres",
          "x_res_um", "config", "pulvis_version"):
    assert k in a, k
assert a["W_m_J_per_kg"] == 450.0, a["W_m_J_per_kg"]   # v²/2 at 30 m/s
assert a["bonds_broken"] > 0
for k in ("wall_s", "particle_steps_per_s"):
    a.pop(k); b.pop(k)
assert a == b, [k for k in a if a[k] != b.get(k)]
PY
# The pair target runs too (W_m = v²/8).
scene "$T/pair.toml" "" "" "" "" agglomerate
"$BIN" impact "$T/pair.toml" --out "$T/pair" --quiet --no-snapshots > /dev/null 2>&1 || fail "pair run"
/usr/bin/python3 -c "import json,sys; assert json.load(open(sys.argv[1]))['W_m_J_per_kg'] == 112.5" "$T/pair/summary.json" || fail "pair W_m"

bad() {  # bad NAME: the scene $T/NAME.toml must fail with one line and exit 2, writing nothing
  "$BIN" impact "$T/$1.toml" --out "$T/out_$1" > /dev/null 2> "$T/$1.err"
  rc=$?
  [ $rc -eq 2 ] || fail "$1: exit code $rc, expected 2 ($(cat "$T/$1.err"))"
  [ "$(wc -l < "$T/$1.err")" -eq 1 ] || fail "$1: stderr is not one line: $(cat "$T/$1.err")"
  grep -q "$2" "$T/$1.err" || fail "$1: message does not name $2: $(cat "$T/$1.err")"
  [ ! -e "$T/out_$1" ] || fail "$1: output written despite bad input"
}
scene "$T/unknown_key.toml" "poisson = 0.3"; bad unknown_key "material.poisson"
scene "$T/negative_modulus.toml" "" "-2e9"; bad negative_modulus "material.young_Pa"
scene "$T/unstable_dt.toml" "" "" "5.0"; bad unstable_dt "run.dt_safety"
scene "$T/missing_column.toml" "" "" "" "agg_nocol.csv"; bad missing_column "radius_m"
# A bad command line is one line too, naming the program and the option (common/cli_parse.hpp).
"$BIN" impact "$T/ok.toml" --out "$T/out_cli" --no-such-option > /dev/null 2> "$T/cli.err"
rc=$?
[ $rc -eq 2 ] || fail "unknown option: exit code $rc, expected 2"
[ "$(wc -l < "$T/cli.err")" -eq 1 ] || fail "unknown option: stderr is not one line: $(cat "$T/cli.err")"
grep -q "^calibrate_breakage: error: command line: .*--no-such-option" "$T/cli.err" ||
  fail "unknown option: message $(cat "$T/cli.err")"
[ ! -e "$T/out_cli" ] || fail "unknown option: output written"
echo "calibrate_impact_cli: ok"
