#!/usr/bin/env bash
# Two processes of one test binary at once (ctest -j2, two clones sharing a build tree) share no
# scratch files: tests/test_tmp.hpp gives each process its own directory. Runs the test cases
# selected by FILTER (Catch file tags, -#: the test files that write folders) in PAIRS pairs of
# concurrent processes; any failing process fails the test. With the campaign tests' former fixed
# folders (PULVIS_BINARY_DIR/test_output/campaign_*) 7 of 10 such processes failed, so 4 pairs
# catch a shared path all but surely; the selection runs in ~0.2 s per process.
# Usage: concurrent_scratch.sh TEST_BINARY PAIRS FILTER
set -u
bin=$1 pairs=$2 filter=$3
log=$(mktemp -d "${TMPDIR:-/tmp}/pulvis_concurrent_scratch.XXXXXX")
trap 'rm -rf "$log"' EXIT
"$bin" -# "$filter" --list-test-names-only | grep -q . || { echo "FAIL: $filter selects no test"; exit 1; }
failed=0
for ((i = 0; i < pairs; i++)); do
  "$bin" -# "$filter" > "$log/a$i" 2>&1 & a=$!
  "$bin" -# "$filter" > "$log/b$i" 2>&1 & b=$!
  wait $a || { failed=$((failed + 1)); tail -n 20 "$log/a$i"; }
  wait $b || { failed=$((failed + 1)); tail -n 20 "$log/b$i"; }
done
[ $failed -eq 0 ] || { echo "FAIL: $failed of $((2 * pairs)) concurrent processes failed"; exit 1; }
echo "concurrent scratch ok: $((2 * pairs)) processes"
