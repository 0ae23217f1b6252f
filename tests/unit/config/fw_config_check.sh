#!/usr/bin/env bash
# fw_config_check.sh FW EXAMPLES_DIR BAD_TOML [EMULATOR...]: excavator-fw's --config wiring.
# A bad file stops start-up with exit status 2 and one message per problem naming the field;
# the shipped files pass --check-config; command-line flags override the file.
set -uo pipefail
fw=$1 examples=$2 bad=$3
shift 3
run() { "$@" 2>&1; }
failures=0
expect() {  # DESCRIPTION CONDITION...
  local what=$1
  shift
  if "$@"; then echo "ok:   $what"; else echo "FAIL: $what"; failures=$((failures + 1)); fi
}

out=$(run "$@" "$fw" --config "$bad" --check-config); rc=$?
echo "$out"
expect "bad file: exit status 2 (got $rc)" test $rc -eq 2
for part in 'rate_hz = 100000: out of range; allowed [10, 10000] Hz' \
            'bus = "can0": not allowed' \
            'controller.adaptive.gain_K[2] = -3: out of range; allowed [0, 1000000000] N*m*s/rad' \
            'supervisor.data_valid_cycle: unknown key (did you mean supervisor.data_valid_cycles?)'; do
  expect "bad file: message '$part'" grep -qF -- "$part" <<<"$out"
done
out=$(run "$@" "$fw" --config "$bad" --bus udp:47001:47002); rc=$?
expect "bad file without --check-config: exit status 2 before the bus is opened (got $rc)" \
  test $rc -eq 2

for file in paper.toml tuned.toml; do
  out=$(run "$@" "$fw" --config "$examples/$file" --check-config); rc=$?
  expect "$file: --check-config exit status 0 (got $rc)" test $rc -eq 0
done
out=$(run "$@" "$fw" --config "$examples/paper.toml" --check-config)
expect "paper.toml: law adaptive-paper" grep -qx 'law = "adaptive-paper"' <<<"$out"
expect "paper.toml: the printed K" grep -qx 'gain_K = \[2000000, 1500000, 100000\]' <<<"$out"

out=$(run "$@" "$fw" --config "$examples/paper.toml" --rate-hz 500 --controller pd \
        --bus udp:47001:47002 --cycles 3 --check-config); rc=$?
expect "flags override: exit status 0 (got $rc)" test $rc -eq 0
expect "flags override: rate_hz = 500" grep -qx 'rate_hz = 500' <<<"$out"
expect "flags override: law = pd" grep -qx 'law = "pd"' <<<"$out"
expect "flags override: bus" grep -qx 'bus = "udp:47001:47002"' <<<"$out"
expect "flags override: cycle_count = 3" grep -qx 'cycle_count = 3' <<<"$out"

out=$(run "$@" "$fw" --check-config); rc=$?
expect "--check-config without --config: exit status 2 (got $rc)" test $rc -eq 2

[ $failures -eq 0 ] || { echo "$failures check(s) failed"; exit 1; }
echo "excavator-fw --config: all checks passed"
