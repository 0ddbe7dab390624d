#!/usr/bin/env bash
# calibrate_breakage campaign under MPI: two ranks (case i on rank i % 2) give exactly the case
# files and kernels of one process. Skipped (with a message, exit 0) when mpirun is absent or the
# program was built without MPI. Usage: campaign_mpi.sh BIN_DIR SOURCE_DIR
set -euo pipefail
bin=$1 src=$2
cb="$bin/calibrate_breakage"
tiny="$src/data/campaigns/ci_tiny.toml"
if ! command -v mpirun >/dev/null 2>&1; then
  echo "campaign_mpi: SKIPPED (no mpirun on PATH)"
  exit 0
fi
# Not `ldd | grep -q`: under pipefail, grep -q closing the pipe early can fail ldd (SIGPIPE) and
# turn a real run into a silent skip.
if ! ldd "$cb" 2>/dev/null | grep libmpi >/dev/null; then
  echo "campaign_mpi: SKIPPED (calibrate_breakage was built without MPI)"
  exit 0
fi
tmp=$(mktemp -d "${TMPDIR:-/tmp}/campaign_mpi.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# Exit 0, or 2 with "cannot be fitted" (ci_tiny cannot resolve t10, see campaign_cli.sh).
ok_or_unfittable() {
  [ "$1" -eq 0 ] && return 0
  [ "$1" -eq 2 ] && grep -q "cannot be fitted" "$2" && return 0
  fail "exit code $1: $(cat "$2")"
}
set +e
"$cb" campaign "$tiny" -o "$tmp/one" --packing-cache "$tmp/packings" --threads 1 --no-progress \
  --no-plots >"$tmp/one.out" 2>&1
rc=$?
set -e
ok_or_unfittable "$rc" "$tmp/one.out"
set +e
mpirun --allow-run-as-root --oversubscribe -np 2 "$cb" campaign "$tiny" -o "$tmp/two" \
  --packing-cache "$tmp/packings" --threads 1 --no-progress --no-plots >"$tmp/two.out" 2>&1
rc=$?
set -e
ok_or_unfittable "$rc" "$tmp/two.out"
grep -q "x 2 ranks" "$tmp/two.out" || fail "the run did not use 2 ranks: $(cat "$tmp/two.out")"
diff -r "$tmp/one/cases" "$tmp/two/cases" >/dev/null || fail "case files differ between 1 and 2 ranks"
diff "$tmp/one/outcomes.csv" "$tmp/two/outcomes.csv" >/dev/null || fail "outcomes differ"
if [ -e "$tmp/one/kernels_summary.csv" ]; then
  diff "$tmp/one/kernels_summary.csv" "$tmp/two/kernels_summary.csv" ||
    fail "kernels differ between 1 and 2 ranks"
fi

# A bad config under MPI: every rank stops, exit code 2.
sed 's/^repeats = .*/repeats = 0/' "$tiny" >"$tmp/bad.toml"
set +e
mpirun --allow-run-as-root --oversubscribe -np 2 "$cb" campaign "$tmp/bad.toml" -o "$tmp/bad" \
  >/dev/null 2>"$tmp/bad.err"
rc=$?
set -e
[ "$rc" -eq 2 ] || fail "bad config under mpirun: exit code $rc, expected 2"
echo "campaign_mpi: 1 and 2 ranks agree"
