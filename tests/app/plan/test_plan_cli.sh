#!/usr/bin/env bash
# End-to-end `trajdiff plan` with a random-init tiny model: hostile flag values are usage errors (exit
# 2) naming the flag, a stdout that cannot be written is an error (exit 1), and --json parses.
set -euo pipefail
BIN="$1"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$BIN" gen --out "$WORK/data" --logs 1 --seed 4 --config tiny --duration 8 --split-ratios 0,0,1 --quiet > /dev/null
BASE=(plan --data "$WORK/data" --random-init tiny --k 2 --steps 2)
"$BIN" "${BASE[@]}" --json > "$WORK/p.json"
/usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); assert len(j['trajectories'])==2" "$WORK/p.json" \
  || fail "plan --json is not the expected JSON"
# --noise-scale reaches the sampler: the same seed from a smaller x_T plans other trajectories.
"$BIN" "${BASE[@]}" --json --noise-scale 0.2 > "$WORK/cool.json"
/usr/bin/python3 -c "import json,sys; a,b=(json.load(open(f))['trajectories'] for f in sys.argv[1:]); assert a!=b" \
  "$WORK/p.json" "$WORK/cool.json" || fail "plan --noise-scale 0.2 planned the same trajectories as S = 1"

expect_usage() {  # expected message, then the extra flags
  local want="$1"; shift
  set +e; "$BIN" "${BASE[@]}" "$@" > /dev/null 2> "$WORK/err.txt"; local rc=$?; set -e
  [ $rc -eq 2 ] || fail "$*: exit $rc, expected 2 ($(cat "$WORK/err.txt"))"
  grep -qF -- "$want" "$WORK/err.txt" || fail "$*: message $(cat "$WORK/err.txt"), expected '$want'"
}
expect_usage "--eta expects a finite number, got 'nan'" --eta nan       # was silently ignored
expect_usage "--eta expects a finite number, got 'inf'" --eta inf
expect_usage "--index must be in [0, 2147483647], got '-1'" --index -1  # was echoed as 18446744073709551615
expect_usage "--seed must be in [0, 2147483647], got '-3'" --seed -3
expect_usage "--noise-scale must be > 0" --noise-scale 0
expect_usage "--k must be an integer that fits in 32 bits, got '99999999999'" --k 99999999999
! grep -q 18446744073709551615 "$WORK/err.txt" || fail "a wrapped index was printed"

# stdout on a full device: plan --json used to exit 0 with nothing written.
set +e; "$BIN" "${BASE[@]}" --json > /dev/full 2> "$WORK/err.txt"; rc=$?; set -e
[ $rc -eq 1 ] || fail "plan --json > /dev/full should exit 1, got $rc"
grep -q "cannot write to standard output: No space left on device" "$WORK/err.txt" || fail "stdout error: $(cat "$WORK/err.txt")"
echo "plan CLI OK"
