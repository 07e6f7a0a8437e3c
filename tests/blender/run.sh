#!/bin/bash
# tests/blender/run.sh - run every tests/blender/test_*.py on every Blender tools/blender.sh finds.
#
#   tests/blender/run.sh                    # all files on all Blenders
#   tests/blender/run.sh test_reference     # only files whose name contains one of the words
#   SKINLAB_BLENDERS="host sid" tests/blender/run.sh   # only these Blenders (CI ignores this)
#
# Each (Blender, file) runs as `blender --background --factory-startup --python-exit-code 1 --python FILE`, two at a
# time (2 cores), in its own mount namespace (blender-chroot.sh unmounts /proc and the repository when a run ends:
# a private namespace keeps a neighbour's run, ours or another engineer's, from pulling them away under us).
# Logs: build/blender-tests/NAME/FILE.log. A file may restrict the Blender versions it applies to with a line
#   # skinlab-blender: >=5.2        (or <5.0; several conditions on one line, space-separated, all must hold)
# and is then listed as "n/a" on the others, never silently dropped.
# With CI=true a missing Blender, or any skipped test case, is a failure.
# The last line of the output is "N passed, N failed", N counting test cases.
set -uo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
LOGS="$REPO/build/blender-tests"
TIMEOUT="${SKINLAB_TEST_TIMEOUT:-600}"
CI="${CI:-false}"
BLENDER_TOOL="$REPO/tools/blender.sh"

if [ "${1:-}" = "--one" ]; then
  # Internal: run one (Blender, file) pair; writes FILE.log and FILE.result ("passed failed skipped rc seconds").
  name="$2"; file="$3"; log="$4"; res="$5"
  start=$(date +%s.%N)
  # SKINLAB_* variables reach the Blender inside a chroot; the tests read SKINLAB_CI for the CI rules.
  SKINLAB_CI="$CI" timeout -k 10 "$TIMEOUT" unshare --mount --propagation private \
    "$BLENDER_TOOL" run "$name" --background --factory-startup --python-exit-code 1 --python "$file" \
    >"$log" 2>&1 </dev/null
  rc=$?
  secs=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  ran=$(sed -n 's/^Ran \([0-9][0-9]*\) tests\{0,1\} in .*/\1/p' "$log" | tail -n 1)
  summary=$(grep -E '^(OK|FAILED)( \(.*\))?$' "$log" | tail -n 1)
  num() { echo "$summary" | sed -n "s/.*$1=\([0-9][0-9]*\).*/\1/p"; }
  f=$(num failures); e=$(num errors); s=$(num skipped); u=$(num unexpected\ successes)
  ran=${ran:-0}; f=${f:-0}; e=${e:-0}; s=${s:-0}; u=${u:-0}
  failed=$((f + e + u)); skipped=$s; passed=$((ran - failed - skipped))
  [ "$passed" -ge 0 ] || passed=0  # a failed setUpClass is an error of no test case run
  # No unittest summary (crash, import error, timeout) or an exit code that disagrees with it: the file fails.
  if [ -z "$summary" ] || { [ "$ran" -eq 0 ] && [ "$failed" -eq 0 ]; }; then failed=$((failed + 1));
  elif [ "$rc" -ne 0 ] && [ "$failed" -eq 0 ] && ! { [ "$CI" = true ] && [ "$skipped" -gt 0 ]; }; then failed=1;
  elif [ "$rc" -eq 0 ] && [ "$failed" -gt 0 ]; then
    echo "run.sh: Blender exited 0 although $failed test case(s) failed (common.main should exit 1)" >>"$log"; fi
  [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ] && echo "run.sh: killed after the ${TIMEOUT} s time limit" >>"$log"
  echo "$passed $failed $skipped $rc $secs" >"$res"
  exit 0
fi

# Is version V (X.Y.Z) allowed by the file's "# skinlab-blender:" conditions?
applies() {
  local file="$1" ver="$2" cond op want
  cond=$(sed -n 's/^# skinlab-blender:[[:space:]]*//p' "$file" | head -n 1)
  [ -n "$cond" ] || return 0
  for c in $cond; do
    op=$(echo "$c" | sed 's/[0-9.].*//'); want=${c#"$op"}
    python3 - "$ver" "$op" "$want" <<'EOF' || return 1
import sys
v, op, w = sys.argv[1:]
t = lambda s: tuple(int(x) for x in s.split("."))
a, b = t(v)[:len(t(w))], t(w)
ok = {">=": a >= b, ">": a > b, "<=": a <= b, "<": a < b, "==": a == b, "": a == b}.get(op)
sys.exit(0 if ok else 1)
EOF
  done
  return 0
}

mkdir -p "$LOGS"
status=0
# One run at a time in this checkout: the engineers share build/, and two runs would write the same logs and
# scratch files. A second run waits for the first.
exec 9>"$LOGS/.run.lock"
if ! flock -n 9; then echo "run.sh: another tests/blender/run.sh is running here; waiting for it"; flock 9; fi

# Which Blenders: all that are there; CI needs all three.
# blender-chroot.sh passes SKINLAB_* variables into the chroot unquoted: one with a space ("host sid") would break
# every chroot command line, so keep the selection in a variable of our own.
ONLY="${SKINLAB_BLENDERS:-}"
unset SKINLAB_BLENDERS
# In a private mount namespace too: `list` starts each Blender once (--version), and a neighbour's run ending in the
# same chroot would unmount /proc under it.
mapfile -t FOUND < <(unshare --mount --propagation private "$BLENDER_TOOL" list)
mapfile -t MISSING < <("$BLENDER_TOOL" missing)
if [ "${#MISSING[@]}" -gt 0 ]; then
  if [ "$CI" = true ]; then
    echo "run.sh: FAIL: Blender(s) missing in CI: ${MISSING[*]} (run tools/blender.sh setup)"; status=1
  else
    echo "run.sh: note: Blender(s) missing here, not tested: ${MISSING[*]} (tools/blender.sh setup makes them)"
  fi
fi
if [ -n "$ONLY" ] && [ "$CI" != true ]; then
  sel=()
  for l in "${FOUND[@]}"; do for w in $ONLY; do [ "${l%% *}" = "$w" ] && sel+=("$l"); done; done
  FOUND=("${sel[@]}")
  echo "run.sh: only these Blenders (SKINLAB_BLENDERS): $ONLY"
fi
echo "run.sh: Blenders: $(printf '%s; ' "${FOUND[@]}")"

FILES=()
for f in "$HERE"/test_*.py; do
  [ -e "$f" ] || continue
  if [ $# -gt 0 ]; then
    keep=0; for w in "$@"; do case "$(basename "$f")" in *"$w"*) keep=1 ;; esac; done
    [ $keep -eq 1 ] || continue
  fi
  FILES+=("$f")
done
if [ "${#FILES[@]}" -eq 0 ]; then echo "run.sh: no test files"; echo "0 passed, 1 failed"; exit 1; fi

# Jobs, one a line: NAME VERSION FILE.
JOBS=()
NA=()
BROKEN=0
for l in "${FOUND[@]}"; do
  name=${l%% *}; ver=${l#* }
  # blender.sh prints no version for a Blender that is there but does not start.
  if [ -z "$ver" ] || [ "$ver" = "$name" ]; then
    echo "FAIL  $name: its Blender does not start; tools/blender.sh run $name --version says:"
    unshare --mount --propagation private "$BLENDER_TOOL" run "$name" --version 2>&1 | tail -n 5 | sed 's/^/      | /'
    BROKEN=$((BROKEN + 1))
    continue
  fi
  for f in "${FILES[@]}"; do
    if applies "$f" "$ver"; then JOBS+=("$name $ver $f"); else NA+=("$name $ver $(basename "$f")"); fi
  done
done
for j in "${NA[@]}"; do
  set -- $j
  echo "n/a   $1 $2  $3  ($(sed -n 's/^# skinlab-blender:[[:space:]]*//p' "$REPO/tests/blender/$3" | head -n 1) only)"
done

# The protocol itself, on each Blender: a file whose test fails must make Blender exit 1 and a passing one exit 0
# (common.main's sys.exit), or no result below could be trusted.
PROBE="$LOGS/protocol"
mkdir -p "$PROBE"
for kind in pass fail; do
  cat >"$PROBE/probe_$kind.py" <<EOF
import os, sys
sys.path.insert(0, "$HERE")
import common, unittest
class Probe(unittest.TestCase):
    def test_it(self):
        self.assertEqual(1, 1 if "$kind" == "pass" else 2)
common.main()
EOF
done
for l in "${FOUND[@]}"; do
  name=${l%% *}; ver=${l#* }
  [ -n "$ver" ] && [ "$ver" != "$name" ] || continue
  for kind in pass fail; do
    unshare --mount --propagation private "$BLENDER_TOOL" run "$name" --background --factory-startup \
      --python-exit-code 1 --python "$PROBE/probe_$kind.py" >"$PROBE/$name-$kind.log" 2>&1 </dev/null
    rc=$?; want=0; [ $kind = fail ] && want=1
    if [ $rc -ne $want ]; then
      echo "FAIL  $name: a test file that should $kind exits $rc, not $want (see ${PROBE#"$REPO"/}/$name-$kind.log)"
      BROKEN=$((BROKEN + 1))
    fi
  done
done
echo "run.sh: protocol checked on each Blender (a failing test file exits 1, a passing one 0)"

t0=$(date +%s)
for j in "${JOBS[@]}"; do echo "$j"; done | sort -r -k1,1 | while read -r name ver file; do
  mkdir -p "$LOGS/$name"
  b=$(basename "$file" .py)
  rm -f "$LOGS/$name/$b.result"  # never report a previous run's result
  printf '%s\0%s\0%s\0%s\0' "$name" "$file" "$LOGS/$name/$b.log" "$LOGS/$name/$b.result"
done | xargs -0 -r -n 4 -P "${SKINLAB_TEST_JOBS:-2}" "$HERE/run.sh" --one 9>&-  # the Blenders need not hold the lock

# Report, one line a (Blender, file), in a stable order.
P=0; F=0; S=0
for j in "${JOBS[@]}"; do
  set -- $j
  name=$1; ver=$2; b=$(basename "$3" .py)
  res="$LOGS/$name/$b.result"
  if [ -f "$res" ]; then read -r p f s rc secs <"$res"; else p=0; f=1; s=0; rc=-1; secs=0; fi
  if [ "$CI" = true ] && [ "$s" -gt 0 ]; then f=$((f + s)); fi
  word=PASS; [ "$f" -gt 0 ] && { word=FAIL; status=1; }
  printf '%-5s %-7s %-6s %-32s %3d passed %2d failed %2d skipped  rc=%-3s %6.1f s  %s\n' \
    "$word" "$name" "$ver" "$b.py" "$p" "$f" "$s" "$rc" "$secs" "${LOGS#"$REPO"/}/$name/$b.log"
  if [ "$f" -gt 0 ]; then
    grep -E '^(FAIL|ERROR):|Error|error:|^run.sh:' "$LOGS/$name/$b.log" 2>/dev/null | head -n 6 | sed 's/^/      | /'
  fi
  # A skip names the tool it missed: show why.
  [ "$s" -gt 0 ] && grep -E "\.\.\. skipped " "$LOGS/$name/$b.log" | head -n 5 | sed 's/^/      | /'

  P=$((P + p)); F=$((F + f)); S=$((S + s))
done
echo "run.sh: ${#JOBS[@]} runs, ${#NA[@]} n/a, $S skipped, $(( $(date +%s) - t0 )) s;" \
  "missing Blenders: ${MISSING[*]:-none}"
# A missing Blender in CI counts as one failed case, so the summary can never read "0 failed" then.
if [ "$CI" = true ] && [ "${#MISSING[@]}" -gt 0 ]; then F=$((F + ${#MISSING[@]})); fi
F=$((F + BROKEN))
[ "$F" -gt 0 ] && status=1
echo "$P passed, $F failed"
exit $status
