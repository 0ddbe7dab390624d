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

# ---- impact: FCC agglomerate of 100 um spheres, 1.2 mm across (as calibrate_impact_cli.sh).
/usr/bin/python3 - "$T/agg.csv" <<'PY'
import math, sys
R = 100e-6; D = 1.2e-3; a = 2 * math.sqrt(2) * R; n = int(D / a) + 2
with open(sys.argv[1], "w") as f:
    f.write("x_m,y_m,z_m,radius_m\n")
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            for k in range(-n, n + 1):
                for b in ((0, 0, 0), (.5, .5, 0), (.5, 0, .5), (0, .5, .5)):
                    x, y, z = (i + b[0]) * a, (j + b[1]) * a, (k + b[2]) * a
                    if x * x + y * y + z * z <= D * D / 4:
                        f.write(f"{x!r},{y!r},{z!r},{R!r}\n")
PY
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

# Unknown preset: one line naming --fidelity, exit 2, nothing written.
"$BIN" impact "$T/imp_free.toml" --fidelity finest --out "$T/imp_bad" --quiet > /dev/null 2> "$T/bad.err"
rc=$?
[ $rc -eq 2 ] || fail "impact --fidelity finest: exit $rc, expected 2 ($(cat "$T/bad.err"))"
[ "$(wc -l < "$T/bad.err")" -eq 1 ] || fail "impact: stderr not one line: $(cat "$T/bad.err")"
grep -q -- "--fidelity" "$T/bad.err" || fail "impact: message does not name --fidelity"
[ ! -e "$T/imp_bad" ] || fail "impact: output written despite a bad preset"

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

# ---- bed: a periodic simple cubic packing file (as calibrate_bed_cli.sh).
{
  echo "# box_m = 0.002,0.002,0.002"
  echo "x_m,y_m,z_m,radius_m"
  awk 'BEGIN { for (i = 0; i < 10; i++) for (j = 0; j < 10; j++) for (k = 0; k < 10; k++)
    printf "%.6e,%.6e,%.6e,0.0001\n", (2*i+1)*1e-4, (2*j+1)*1e-4, (2*k+1)*1e-4 }'
} > "$T/pack.csv"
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
"$BIN" bed "$T/bed_free.toml" --fidelity finest --out "$T/bed_bad" --quiet > /dev/null 2> "$T/bbad.err"
rc=$?
[ $rc -eq 2 ] || fail "bed --fidelity finest: exit $rc, expected 2 ($(cat "$T/bbad.err"))"
[ "$(wc -l < "$T/bbad.err")" -eq 1 ] || fail "bed: stderr not one line: $(cat "$T/bbad.err")"
grep -q -- "--fidelity" "$T/bbad.err" || fail "bed: message does not name --fidelity"
[ ! -e "$T/bed_bad" ] || fail "bed: output written despite a bad preset"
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
