#!/usr/bin/env bash
# A misspelt preset name in a config's key fidelity = "NAME" (impact and bed scenes: top-level
# `fidelity`; campaign: `[campaign] fidelity`) is an input error even when --fidelity on the
# command line overrides the key (coupling::choose_fidelity checks both): exit code 2, one stderr
# line naming the file, the key, the bad value and the list of names, and nothing written. The
# scenes are otherwise valid (the fixtures of fidelity_impact_bed_cli.sh and ci_tiny.toml), so the
# message, not just the exit code, pins the cause. No simulation runs: well under a second.
# Usage: fidelity_key_cli.sh BIN_DIR SOURCE_DIR
set -u
BIN="$1/calibrate_breakage"
[ -x "$BIN" ] || BIN="$(find "$(dirname "$1")" -name calibrate_breakage -type f -perm -u+x | head -1)"
SRC="$2"
T=$(mktemp -d "${TMPDIR:-/tmp}/pulvis_fidelity_key_cli.XXXXXX")
trap 'rm -rf "$T"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
. "$SRC/tests/apps/lib/fixtures.sh"

fcc_agglomerate_csv "$T/agg.csv"
cat > "$T/imp.toml" <<TOML
fidelity = "finest"
$(material_table impact)
[agglomerate]
packing = "agg.csv"
[impact]
target = "plane"
speed_m_s = 30
[run]
end_time_s = 5e-5
TOML

cubic_bed_packing_csv "$T/pack.csv"
cat > "$T/bed.toml" <<TOML
fidelity = "finest"
$(material_table bed)
[agglomerates]
packing_file = "$T/pack.csv"
[feed]
sizes_mm = [0.8]
[bed]
solid_fraction = 0.15
[loading]
mode = "shear"
strain_rate_1_s = 100
end_strain = 0.02
[run]
samples = 10
TOML

sed 's/^repeats = .*/repeats = 2\nfidelity = "finest"/' "$SRC/data/campaigns/ci_tiny.toml" > "$T/camp.toml"
grep -q '^fidelity = "finest"' "$T/camp.toml" || fail "ci_tiny.toml: no repeats line to put the key after"

# bad_key NAME KEY SUBCOMMAND ARGS...: exit 2, one line naming FILE: key 'KEY' = "finest" and
# the names, no output folder.
bad_key() {
  local name=$1 key=$2 file=$T/$1.toml
  "$BIN" "${@:3}" > /dev/null 2> "$T/$name.err"
  local rc=$?
  [ $rc -eq 2 ] || fail "$name ${*:3}: exit $rc, expected 2 ($(cat "$T/$name.err"))"
  [ "$(wc -l < "$T/$name.err")" -eq 1 ] || fail "$name: stderr not one line: $(cat "$T/$name.err")"
  grep -qF -- "$file: key '$key' = \"finest\"" "$T/$name.err" ||
    fail "$name: message does not name $file, key $key and value \"finest\": $(cat "$T/$name.err")"
  grep -qF -- "fast|balanced|accurate" "$T/$name.err" ||
    fail "$name: message does not list the names: $(cat "$T/$name.err")"
  [ ! -e "$T/out_$name" ] || fail "$name: output written despite a bad key"
}
for p in fast accurate; do
  bad_key imp fidelity impact "$T/imp.toml" --fidelity $p --out "$T/out_imp" --quiet --no-snapshots
  bad_key bed fidelity bed "$T/bed.toml" --fidelity $p --out "$T/out_bed" --quiet
  bad_key camp campaign.fidelity campaign "$T/camp.toml" --fidelity $p -o "$T/out_camp" --no-progress
done
# Without --fidelity the key is the preset, and is refused the same way.
bad_key imp fidelity impact "$T/imp.toml" --out "$T/out_imp" --quiet --no-snapshots
bad_key camp campaign.fidelity campaign "$T/camp.toml" -o "$T/out_camp" --no-progress
# A bad --fidelity over a bad key is still an error (either may be named).
"$BIN" bed "$T/bed.toml" --fidelity finer --out "$T/out_bed" --quiet > /dev/null 2> "$T/both.err"
rc=$?
[ $rc -eq 2 ] || fail "bad --fidelity over a bad key: exit $rc ($(cat "$T/both.err"))"
echo "fidelity_key_cli: ok"
