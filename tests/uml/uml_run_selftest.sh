#!/bin/bash
# Self-test of uml-run.sh: exit status, timeout, environment, interface count, missing kernel.
set -u
here="$(cd "$(dirname "$0")" && pwd)"
run="$here/uml-run.sh"
failures=0
expect() {  # expect STATUS DESCRIPTION -- COMMAND...
  local want="$1" what="$2"
  shift 3
  local output status
  output=$("$@" 2>&1)
  status=$?
  if [ "$status" -ne "$want" ]; then
    echo "FAIL: $what: status $status, expected $want; output:"
    echo "$output" | tail -n 20
    failures=$((failures + 1))
  else
    echo "ok: $what"
  fi
  LAST_OUTPUT="$output"
}

expect 125 "missing kernel is reported" -- env UML_KERNEL=/nonexistent/linux.uml "$run" true
case "$LAST_OUTPUT" in
  *"user-mode-linux"*) ;;
  *) echo "FAIL: missing-kernel message does not name the package: $LAST_OUTPUT"; failures=$((failures + 1)) ;;
esac
expect 125 "no command is refused" -- "$run"
# One boot checks status, environment, output, cwd, vcan0 and vcan1 (-n 2).
expect 7 "status, -e, -n, output and cwd" -- "$run" -n 2 -e 'GREETING=hello world' \
  'echo "[$GREETING]"; pwd; ip link show vcan0 >/dev/null && ip link show vcan1 >/dev/null && exit 7'
case "$LAST_OUTPUT" in
  *"[hello world]"*"$PWD"*) ;;
  *) echo "FAIL: output/environment/cwd not as expected: $LAST_OUTPUT"; failures=$((failures + 1)) ;;
esac
expect 124 "timeout inside" -- "$run" -t 1 'sleep 30'

[ "$failures" -eq 0 ] && echo "uml-run.sh self-test passed" || echo "uml-run.sh self-test: $failures failure(s)"
exit $((failures > 0))
