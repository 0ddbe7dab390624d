#!/usr/bin/env bash
# calibrate_breakage brazilian: a calibration on a small lattice disc writes calibration.json,
# brazilian.csv and a material.toml that `impact` accepts through material_file; bad input
# (target strength <= 0, a disc thinner than two spheres, a bracket without a sign change) ->
# one stderr line, exit code 2, nothing written.
set -u
BIN="$1/calibrate_breakage"
SRC="$2"
T=$(mktemp -d "${TMPDIR:-/tmp}/pulvis_brazilian_cli.XXXXXX")
trap 'rm -rf "$T"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
. "$SRC/tests/apps/lib/fixtures.sh"

# FCC disc of 100 um spheres, 1.6 mm across (8 spheres), 0.6 mm thick, axis z.
fcc_lattice_csv "$T/disc.csv" disc 1.6e-3 0.6e-3

coal() {  # coal FILE TARGET_PA [extra [brazilian] lines]
  cat > "$1" <<TOML
name = "test coal"
[measured]
tensile_strength_Pa = $2
hgi = 55
$(material_table impact 1e9)
[brazilian]
disc_file = "disc.csv"
diameter_mm = 1.6
thickness_mm = 0.6
specimens = 1
tolerance_rel = 0.05
quasi_static_tolerance = 0.2
$3
TOML
}

coal "$T/ok.toml" 4e5 ""
"$BIN" brazilian "$T/ok.toml" --out "$T/cal" --quiet > "$T/out.txt" 2> "$T/err.txt" || fail "calibration: $(cat "$T/err.txt")"
for f in calibration.json brazilian.csv material.toml snapshots/specimen_0.xmf snapshots/specimen_0_cracks.csv; do
  [ -s "$T/cal/$f" ] || fail "missing $f"
done
[ "$(head -1 "$T/cal/brazilian.csv")" = "specimen,normal_cohesion_Pa,displacement_m,force_N" ] || fail "brazilian.csv header"
grep -q "MPa" "$T/out.txt" || fail "printed numbers carry units"
/usr/bin/python3 - "$T/cal/calibration.json" <<'PY' || fail "calibration.json"
import json, sys
c = json.load(open(sys.argv[1]))
for k in ("target_tensile_strength_Pa", "simulated_tensile_strength_Pa", "simulated_std_Pa",
          "normal_cohesion_Pa", "shear_cohesion_Pa", "specimens", "normal_cohesion_uncertainty_Pa",
          "iterations", "pulvis_version", "config"):
    assert k in c, k
assert abs(c["simulated_tensile_strength_Pa"] - 4e5) <= 0.05 * 4e5, c["simulated_tensile_strength_Pa"]
assert abs(c["shear_cohesion_Pa"] - 0.5 * c["normal_cohesion_Pa"]) < 1e-6 * c["normal_cohesion_Pa"]
# one packing seed per specimen (distinct by construction: SplitMix64 of seed and index)
assert len(c["packing_seeds"]) == c["specimens"] and len(set(c["packing_seeds"])) == c["specimens"]
PY
# The calibrated material file is accepted by `impact` as it is.
/usr/bin/python3 - "$T/agg.csv" <<'PY'
import sys
R = 100e-6
with open(sys.argv[1], "w") as f:
    f.write("x_m,y_m,z_m,radius_m\n")
    for i in range(3):
        f.write(f"{2 * R * i!r},0,0,{R!r}\n")
PY
cat > "$T/impact.toml" <<TOML
material_file = "cal/material.toml"
[agglomerate]
packing = "agg.csv"
[impact]
target = "plane"
speed_m_s = 1
[run]
end_time_s = 2e-5
TOML
sed -i 's/^\[impact\]/[impact]\nquiet_time_s = 5e-6/' "$T/impact.toml"
"$BIN" impact "$T/impact.toml" --out "$T/imp" --quiet --no-snapshots > /dev/null 2> "$T/imp.err" || fail "impact with material_file: $(cat "$T/imp.err")"

bad() {  # bad NAME PATTERN
  "$BIN" brazilian "$T/$1.toml" --out "$T/out_$1" --quiet > /dev/null 2> "$T/$1.err"
  rc=$?
  [ $rc -eq 2 ] || fail "$1: exit code $rc, expected 2 ($(cat "$T/$1.err"))"
  [ "$(wc -l < "$T/$1.err")" -eq 1 ] || fail "$1: stderr is not one line: $(cat "$T/$1.err")"
  grep -q "$2" "$T/$1.err" || fail "$1: message does not name $2: $(cat "$T/$1.err")"
  [ ! -e "$T/out_$1" ] || fail "$1: output written despite bad input"
}
coal "$T/zero_target.toml" 0 ""; bad zero_target "measured.tensile_strength_Pa"
coal "$T/thin.toml" 4e5 "" ; sed -i 's/^thickness_mm = 0.6/thickness_mm = 0.3/' "$T/thin.toml"; bad thin "brazilian.thickness_mm"
coal "$T/no_sign_change.toml" 4e5 "bracket_Pa = [5e4, 1e5]
quasi_static_check = false"; bad no_sign_change "brazilian.bracket_Pa"
# --fidelity: an unknown preset is bad input (exit 2, one line naming the option, nothing written)
coal "$T/fid.toml" 4e5 ""
"$BIN" brazilian "$T/fid.toml" --fidelity quick --out "$T/out_fid" --quiet > /dev/null 2> "$T/fid.err"
rc=$?
[ $rc -eq 2 ] || fail "--fidelity quick: exit code $rc, expected 2 ($(cat "$T/fid.err"))"
[ "$(wc -l < "$T/fid.err")" -eq 1 ] || fail "--fidelity quick: stderr is not one line"
grep -q -- "--fidelity" "$T/fid.err" || fail "--fidelity quick: $(cat "$T/fid.err")"
[ ! -e "$T/out_fid" ] || fail "--fidelity quick: output written despite bad input"
echo "calibrate_brazilian_cli: ok"
