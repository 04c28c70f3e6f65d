#!/usr/bin/env bash
# Run the fast test suite N times (default 3) with one busy process per core beside it.
#
#   scripts/stress_suite.sh [N] [extra pytest arguments ...]
#
# A race that an idle machine hides (a signal landing mid-write, a worker that answers late)
# shows under load: this is how the suite is checked before a stop. The busy processes are
# stopped by their pid when the runs end, however they end (a trap on EXIT, INT and TERM).
# Exits 0 only when every run passed; the last line counts the runs that passed.
set -u
cd "$(dirname "$0")/.."

runs=${1:-3}
shift $(( $# > 0 ? 1 : 0 ))
case $runs in
    ''|*[!0-9]*|0) echo "stress_suite.sh: N must be an integer >= 1; got '$runs'" >&2; exit 2 ;;
esac

python=python
[ -x .venv/bin/python ] && python=.venv/bin/python
cores=$(nproc 2>/dev/null || echo 2)

busy=()
suite=
stop_busy() {
    [ -n "$suite" ] && kill "$suite" 2>/dev/null
    for pid in "${busy[@]}"; do kill "$pid" 2>/dev/null; done
    for pid in "${busy[@]}"; do wait "$pid" 2>/dev/null; done
    busy=()
}
trap stop_busy EXIT
trap 'stop_busy; exit 130' INT
trap 'stop_busy; exit 143' TERM

for _ in $(seq "$cores"); do
    ( while :; do :; done ) &
    busy+=("$!")
done
echo "stress_suite.sh: $runs runs of the fast suite beside $cores busy processes (pids ${busy[*]})"

passed=0
failed=0
for i in $(seq "$runs"); do
    start=$(date +%s)
    # in the background and waited for, so that a signal to this script stops the run at once
    "$python" -m pytest -q -m "not slow" -p no:cacheprovider "$@" &
    suite=$!
    wait "$suite"
    code=$?
    suite=
    if [ "$code" -eq 0 ]; then
        passed=$((passed + 1)); verdict=passed
    else
        failed=$((failed + 1)); verdict="FAILED (exit $code)"
    fi
    echo "stress_suite.sh: run $i of $runs $verdict in $(( $(date +%s) - start )) s"
done
stop_busy
echo "stress_suite.sh: $passed of $runs runs passed under load"
[ "$failed" -eq 0 ]
