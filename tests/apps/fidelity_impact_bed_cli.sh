#!/usr/bin/env bash
# calibrate_breakage impact|bed --fidelity NAME (README "Fidelity presets"): an unknown preset is
# one stderr line and exit code 2 with nothing written; a preset sets the knobs the scene leaves
# out and an explicit key wins. The expected values are read from the README's preset table (the
# documented truth), not from an earlier run; and the recorded dt_safety is checked to be the one
# used (dt_s scales with it: dt = dt_safety x the P-wave step of the same spheres, MODEL.md 1.6).
# Both scenes use packing files (no packing generator: seconds), so spheres_across is recorded as
# not applied; the reader's spheres_across -> sphere radius is tests/coupling/test_fidelity.cpp.
set -u
BIN="$1/calibrate_breakage"
[ -x "$BIN" ] || BIN="$(find "$(dirname "$1")" -name calibrate_breakage -type f -perm -u+x | head -1)"
SRC="$2"
T=$(mktemp -d "${TMPDIR:-/tmp}/pulvis_fidelity_cli.XXXXXX")
trap 'rm -rf "$T"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# The README table "| preset | impact: ... | bed: ... |" as JSON {preset: {column: value}}.
/usr/bin/python3 - "$SRC/README.md" > "$T/table.json" <<'PY' || fail "README preset table not found"
import json, sys
lines = open(sys.argv[1], encoding="utf-8").read().splitlines()
head = next(i for i, l in enumerate(lines) if l.startswith("| preset |") and "bed: `bed.agglomerates`" in l)
cols = [c.strip().replace("`", "") for c in lines[head].strip("|").split("|")]
table = {}
for l in lines[head + 2:]:
    if not l.startswith("|"):
        break
    cells = [c.strip().replace("`", "") for c in l.strip("|").split("|")]
    table[cells[0]] = {c: float(v) for c, v in zip(cols[1:], cells[1:])}
assert set(table) == {"fast", "balanced", "accurate"}, table
json.dump(table, sys.stdout)
PY

# ---- impact: the FCC agglomerate of calibrate_impact_cli.sh.
. "$SRC/tests/apps/lib/fixtures.sh"
fcc_agglomerate_csv "$T/agg.csv"
impact_scene() {  # FILE [run-table line]
  cat > "$1" <<TOML
[material]
young_Pa = 2e9
stiffness_ratio = 0.4
density_kg_m3 = 1300
friction_deg = 30
normal_cohesion_Pa = 2e6
shear_cohesion_Pa = 1e6
alpha_r = 2
alpha_tw = 2
interaction_ratio = 1.05
[agglomerate]
packing = "agg.csv"
[impact]
target = "plane"
speed_m_s = 30
orientation_seed = 7
[run]
end_time_s = 5e-5
$2
TOML
}
impact_scene "$T/imp_free.toml" ""
impact_scene "$T/imp_dt.toml" "dt_safety = 0.5"

bad_preset() {  # SUBCOMMAND SCENE: an unknown preset is one line naming --fidelity, exit 2, no output
  "$BIN" "$1" "$2" --fidelity finest --out "$T/bad_$1" --quiet > /dev/null 2> "$T/bad_$1.err"
  local rc=$?
  [ $rc -eq 2 ] || fail "$1 --fidelity finest: exit $rc, expected 2 ($(cat "$T/bad_$1.err"))"
  [ "$(wc -l < "$T/bad_$1.err")" -eq 1 ] || fail "$1: stderr not one line: $(cat "$T/bad_$1.err")"
  grep -q -- "--fidelity" "$T/bad_$1.err" || fail "$1: message does not name --fidelity"
  [ ! -e "$T/bad_$1" ] || fail "$1: output written despite a bad preset"
}
bad_preset impact "$T/imp_free.toml"

for p in fast accurate; do
  "$BIN" impact "$T/imp_free.toml" --fidelity $p --out "$T/imp_$p" --quiet --no-snapshots \
    > /dev/null 2> "$T/imp_$p.err" || fail "impact --fidelity $p: $(cat "$T/imp_$p.err")"
done
"$BIN" impact "$T/imp_dt.toml" --fidelity accurate --out "$T/imp_explicit" --quiet --no-snapshots \
  > /dev/null 2> "$T/imp_explicit.err" || fail "impact explicit: $(cat "$T/imp_explicit.err")"
/usr/bin/python3 - "$T" <<'PY' || fail "impact: recorded knobs differ from the README table"
import json, sys
T = sys.argv[1]
table = json.load(open(f"{T}/table.json"))
col = "impact: run.dt_safety"
run = {k: json.load(open(f"{T}/imp_{k}/summary.json")) for k in ("fast", "accurate", "explicit")}
for p in ("fast", "accurate"):
    s = run[p]
    assert s["fidelity"] == p, s["fidelity"]
    assert s["dt_safety"] == table[p][col], (p, s["dt_safety"], table[p][col])
    assert "run.dt_safety" in s["fidelity_from_preset"], s["fidelity_from_preset"]
    # A packing file is used as it is: the preset's spheres_across does not apply.
    assert s["fidelity_not_applied"] == ["agglomerate.spheres_across"], s["fidelity_not_applied"]
    assert s["sphere_radius_um"] is None and s["spheres_across"] is None
# Same spheres, same material: dt_s / dt_safety is the same P-wave step (to the 10 digits of
# the summary's numbers).
ratio = run["fast"]["dt_s"] / run["accurate"]["dt_s"]
want = table["fast"][col] / table["accurate"][col]
assert abs(ratio / want - 1) < 1e-8, (ratio, want)
# Explicit run.dt_safety = 0.5 wins over accurate's.
e = run["explicit"]
assert table["accurate"][col] != 0.5
assert e["fidelity"] == "accurate" and e["dt_safety"] == 0.5, e["dt_safety"]
assert "run.dt_safety" in e["fidelity_from_config"] and "run.dt_safety" not in e["fidelity_from_preset"]
assert abs(e["dt_s"] / run["fast"]["dt_s"] - 0.5 / table["fast"][col]) < 1e-8
PY

# ---- bed: the periodic simple cubic packing of calibrate_bed_cli.sh.
cubic_bed_packing_csv "$T/pack.csv"
bed_scene() {  # FILE [bed-table lines] [run-table lines]
  cat > "$1" <<TOML
[material]
young_Pa = 1e8
stiffness_ratio = 0.46
density_kg_m3 = 1350
friction_deg = 30
normal_cohesion_Pa = 1e6
shear_cohesion_Pa = 5e5
alpha_r = 2
alpha_tw = 2
interaction_ratio = 1.05
[agglomerates]
packing_file = "$T/pack.csv"
[feed]
sizes_mm = [0.8]
[bed]
solid_fraction = 0.15
$2
[loading]
mode = "shear"
strain_rate_1_s = 100
end_strain = 0.02
[run]
samples = 10
$3
TOML
}
bed_scene "$T/bed_free.toml" "" ""
bed_scene "$T/bed_explicit.toml" "agglomerates = 10" "dt_safety = 0.5"
bad_preset bed "$T/bed_free.toml"
"$BIN" bed "$T/bed_free.toml" --fidelity balanced --out "$T/bed_balanced" --quiet \
  > /dev/null 2> "$T/bed_balanced.err" || fail "bed balanced: $(cat "$T/bed_balanced.err")"
"$BIN" bed "$T/bed_explicit.toml" --fidelity accurate --out "$T/bed_explicit" --quiet \
  > /dev/null 2> "$T/bed_explicit.err" || fail "bed explicit: $(cat "$T/bed_explicit.err")"
/usr/bin/python3 - "$T" <<'PY' || fail "bed: recorded knobs differ from the README table"
import json, sys
T = sys.argv[1]
table = json.load(open(f"{T}/table.json"))
b = json.load(open(f"{T}/bed_balanced/summary.json"))
e = json.load(open(f"{T}/bed_explicit/summary.json"))
assert b["fidelity"] == "balanced"
assert b["dt_safety"] == table["balanced"]["bed: run.dt_safety"], b["dt_safety"]
# The preset's agglomerate count is what the cell holds (summary agglomerates = parents placed).
assert b["agglomerates"] == table["balanced"]["bed: bed.agglomerates"], b["agglomerates"]
assert sorted(b["fidelity_from_preset"]) == ["bed.agglomerates", "run.dt_safety"], b["fidelity_from_preset"]
assert b["fidelity_not_applied"] == ["agglomerates.spheres_across"], b["fidelity_not_applied"]
# Explicit keys win over accurate's (which differ from them).
assert table["accurate"]["bed: bed.agglomerates"] != 10 and table["accurate"]["bed: run.dt_safety"] != 0.5
assert e["fidelity"] == "accurate" and e["agglomerates"] == 10 and e["dt_safety"] == 0.5, e
assert sorted(e["fidelity_from_config"]) == ["bed.agglomerates", "run.dt_safety"], e["fidelity_from_config"]
assert e["fidelity_from_preset"] == []
# dt_s / dt_safety: the same spheres' P-wave step in both runs.
assert abs((b["dt_s"] / b["dt_safety"]) / (e["dt_s"] / e["dt_safety"]) - 1) < 1e-8, (b["dt_s"], e["dt_s"])
PY
echo "fidelity_impact_bed_cli: ok"
