#!/usr/bin/env bash
# check-install.sh: install the build tree into a staging directory (DESTDIR) and check the layout
# that docs/deploy.md documents, the systemd units (systemd-analyze verify, when available) and
# that the installed configuration loads (excavator-fw --config FILE --check-config, when built),
# the SDK (headers, static libraries, CMake package) and the Debian packages' own files. Run by
# ctest as deploy.install_layout (the configured prefix) and deploy.install_prefix (relocated with
# `cmake --install --prefix`); exit 0 pass, 1 fail.
#
#   check-install.sh --build DIR [--prefix P] --bindir /usr/local/bin \
#                    --confdir /usr/local/etc/excavator --unitdir /usr/local/lib/systemd/system \
#                    --docdir /usr/local/share/doc/... --includedir /usr/local/include \
#                    --libdir /usr/local/lib --mandir /usr/local/share/man \
#                    --datarootdir /usr/local/share --programs "excavator-fw excavator-plant" \
#                    [--man-pages ON|OFF] [--emulator "qemu-aarch64 -L /usr/aarch64-linux-gnu"]
set -euo pipefail

build='' prefix='' bindir='' confdir='' unitdir='' docdir='' emulator='' programs=''
includedir='' libdir='' mandir='' datarootdir='' libexecdir='' man_pages=OFF
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    --prefix) prefix=$2; shift 2 ;;
    --includedir) includedir=$2; shift 2 ;;
    --libdir) libdir=$2; shift 2 ;;
    --libexecdir) libexecdir=$2; shift 2 ;;
    --mandir) mandir=$2; shift 2 ;;
    --datarootdir) datarootdir=$2; shift 2 ;;
    --man-pages) man_pages=$2; shift 2 ;;
    --bindir) bindir=$2; shift 2 ;;
    --confdir) confdir=$2; shift 2 ;;
    --unitdir) unitdir=$2; shift 2 ;;
    --docdir) docdir=$2; shift 2 ;;
    --emulator) emulator=$2; shift 2 ;;
    --emulator=*) emulator=${1#--emulator=}; shift ;;
    --programs=*) programs=${1#--programs=}; shift ;;
    --programs) programs=$2; shift 2 ;;
    *) echo "check-install.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done

stage=$(mktemp -d "${TMPDIR:-/tmp}/exc-install.XXXXXX")
trap 'rm -rf "$stage"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
pass() { echo "ok:   $*"; }

DESTDIR=$stage cmake --install "$build" ${prefix:+--prefix "$prefix"} >"$stage.log" 2>&1 || { cat "$stage.log"; rm -f "$stage.log"; echo "FAIL: cmake --install"; exit 1; }
rm -f "$stage.log"
echo "installed into $stage${prefix:+ with --prefix $prefix}"

expect_file() {  # PATH [executable]
  local path=$stage$1
  if [ ! -f "$path" ]; then
    fail "missing $1"
  elif [ "${2-}" = executable ] && [ ! -x "$path" ]; then
    fail "$1 is not executable"
  else
    pass "$1"
  fi
}

have_fw=0
for program in $programs; do
  expect_file "$bindir/$program" executable
  [ "$program" = excavator-fw ] && have_fw=1
done
[ $have_fw = 1 ] || echo "note: excavator-fw is not built in this configuration; bin/ not checked for it"
expect_file "$confdir/excavator-fw.toml"
expect_file "$confdir/paper.toml"
expect_file "$confdir/tuned.toml"
expect_file "$unitdir/excavator-fw.service"
expect_file "$unitdir/excavator-can@.service"
expect_file "$unitdir/excavator-agent.service"
expect_file "$libexecdir/excavator/excavator-fw-current" executable
expect_file "$docdir/deploy.md"
expect_file "$docdir/protocol.md"
expect_file "$docdir/examples/80-can0.network"
# The SDK (excavator-dev) and the packages' copyright and changelog.
expect_file "$includedir/exc/fw/robust_adaptive.hpp"
expect_file "$includedir/exc/hal/memory_bus.hpp"
expect_file "$libdir/libexc_fw_control.a"
expect_file "$libdir/cmake/excavator-arm-controller/excavator-arm-controllerConfig.cmake"
expect_file "$libdir/cmake/excavator-arm-controller/excavator-arm-controllerConfigVersion.cmake"
expect_file "$libdir/cmake/excavator-arm-controller/excavator-arm-controllerTargets.cmake"
for package in excavator-fw excavator-tools excavator-dev; do
  expect_file "$datarootdir/doc/$package/copyright"
  expect_file "$datarootdir/doc/$package/changelog.gz"
done
if [ "$man_pages" = ON ]; then
  for program in $programs; do
    expect_file "$mandir/man1/$program.1.gz"
    if [ -f "$stage$mandir/man1/$program.1.gz" ] && ! zcat "$stage$mandir/man1/$program.1.gz" | grep -qiE "^\.TH \"?$program[\" ]"; then
      fail "$program.1.gz is no man page of $program (no .TH line)"
    fi
  done
fi

# Nothing may land outside the prefix tree and /etc (a Debian package must not own stray paths).
while IFS= read -r path; do
  case "$path" in
    "$bindir"/*|"$confdir"/*|"$unitdir"/*|"$docdir"/*|"$includedir"/exc/*|"$libdir"/libexc_*.a) ;;
    "$libexecdir"/excavator/excavator-fw-current) ;;
    "$libdir"/cmake/excavator-arm-controller/*|"$datarootdir"/doc/excavator-*/*) ;;
    "$mandir"/man1/excavator-*.1.gz) ;;
    *) fail "unexpected installed file $path" ;;
  esac
done < <(cd "$stage" && find . -type f | sed 's|^\.||')

unit=$stage$unitdir/excavator-fw.service
can_unit=$stage$unitdir/excavator-can@.service
if [ -f "$unit" ]; then
  # The real-time settings and the CAN binding the deployment relies on.
  for line in 'CPUSchedulingPolicy=fifo' 'CPUSchedulingPriority=80' 'LimitMEMLOCK=infinity' \
              'CPUAffinity=1' 'Restart=on-failure' 'RestartSec=2s' \
              'BindsTo=sys-subsystem-net-devices-can0.device' \
              'Requires=excavator-can@can0.service' \
              "ExecStartPre=/bin/sh -c 'test -e /var/lib/excavator-fw/excavator-fw.toml || { cp $confdir/excavator-fw.toml /var/lib/excavator-fw/excavator-fw.toml.seed && sync /var/lib/excavator-fw/excavator-fw.toml.seed && mv /var/lib/excavator-fw/excavator-fw.toml.seed /var/lib/excavator-fw/excavator-fw.toml; }'" \
              "ExecStart=$libexecdir/excavator/excavator-fw-current --run-on-signal --config /var/lib/excavator-fw/excavator-fw.toml --telemetry /var/lib/excavator-fw/telemetry.json" \
              'RestartPreventExitStatus=2 4'; do
    if grep -qxF -- "$line" "$unit"; then pass "excavator-fw.service: $line"; else fail "excavator-fw.service lacks '$line'"; fi
  done
  agent_unit=$stage$unitdir/excavator-agent.service
  current=$stage$libexecdir/excavator/excavator-fw-current
  if grep -q '@[A-Z_]*@' "$unit" "$can_unit" "$agent_unit" "$current"; then
    fail "unsubstituted @VARIABLE@ in a unit or excavator-fw-current"
  fi
  if grep -qxF "exec $bindir/excavator-fw \"\$@\"" "$current"; then
    pass "excavator-fw-current falls back to $bindir/excavator-fw"
  else
    fail "excavator-fw-current does not fall back to $bindir/excavator-fw"
  fi
fi
if [ -f "$can_unit" ]; then
  if grep -q -- 'link set %i type can bitrate 1000000 restart-ms 100$' "$can_unit"; then
    pass "excavator-can@.service: bitrate 1000000 restart-ms 100"
  else
    fail "excavator-can@.service: no 'type can bitrate 1000000 restart-ms 100'"
  fi
fi

# systemd-analyze verify: parses the units and their dependencies. ExecStart must name an existing
# executable, so verify against the staged tree (--root) when this systemd supports it.
if command -v systemd-analyze >/dev/null 2>&1 && [ -f "$unit" ]; then
  verify_dir=$(mktemp -d "${TMPDIR:-/tmp}/exc-verify.XXXXXX")
  cp "$unit" "$can_unit" "$stage$unitdir/excavator-agent.service" "$verify_dir/"
  # ExecStart points into the staged tree for the check only.
  sed -i "s|^ExecStart=$libexecdir/|ExecStart=$stage$libexecdir/|" "$verify_dir/excavator-fw.service"
  sed -i "s|^ExecStart=$bindir/excavator-agent|ExecStart=$stage$bindir/excavator-agent|" "$verify_dir/excavator-agent.service"
  if [ $have_fw = 0 ]; then
    sed -i "s|^ExecStart=.*|ExecStart=/bin/true|" "$verify_dir/excavator-fw.service" "$verify_dir/excavator-agent.service"
  fi
  ln -s excavator-can@.service "$verify_dir/excavator-can@can0.service"
  # verify exits 0 on directives it ignores (unknown keys, bad values), so its output counts too:
  # any line about our units fails; lines about the host's own units (a container) do not.
  rc=0
  out=$(SYSTEMD_UNIT_PATH="$verify_dir:" systemd-analyze verify --man=no \
          "$verify_dir/excavator-fw.service" "$verify_dir/excavator-can@can0.service" \
          "$verify_dir/excavator-agent.service" 2>&1) || rc=$?
  ours=$(printf '%s\n' "$out" | grep -E 'excavator' || true)
  if [ -n "$ours" ]; then
    printf '%s\n' "$ours"
    fail "systemd-analyze verify: problems in our units (exit $rc)"
  elif [ $rc -ne 0 ]; then
    printf '%s\n' "$out"
    fail "systemd-analyze verify exited $rc"
  else
    pass "systemd-analyze verify${out:+ (host messages only: $(printf '%s' "$out" | head -c 200))}"
  fi
  rm -rf "$verify_dir"
else
  echo "SKIP: systemd-analyze not available; units not verified (install systemd to check them)"
fi

# The unit's seed of the machine's configuration, run as written with its folders moved into a
# temporary one: the first start copies the package's file, a later one keeps the machine's.
if [ -f "$unit" ] && [ -f "$stage$confdir/excavator-fw.toml" ]; then
  seed_dir=$(mktemp -d "${TMPDIR:-/tmp}/exc-seed.XXXXXX")
  seed=$(sed -n 's/^ExecStartPre=//p' "$unit" |
         sed "s|/var/lib/excavator-fw|$seed_dir|g; s|$confdir/|$stage$confdir/|g")
  eval "$seed"
  if cmp -s "$seed_dir/excavator-fw.toml" "$stage$confdir/excavator-fw.toml"; then
    pass "ExecStartPre seeds the machine's configuration from the package's"
  else
    fail "ExecStartPre did not seed $seed_dir/excavator-fw.toml"
  fi
  echo '# commissioned on this machine' >> "$seed_dir/excavator-fw.toml"
  eval "$seed"
  if grep -q 'commissioned on this machine' "$seed_dir/excavator-fw.toml" &&
     [ ! -e "$seed_dir/excavator-fw.toml.seed" ]; then
    pass "ExecStartPre keeps an existing machine configuration"
  else
    fail "ExecStartPre overwrote the machine's configuration"
  fi
  rm -rf "$seed_dir"
fi

# The installed configuration files load and validate.
fw=$stage$bindir/excavator-fw
if [ $have_fw = 1 ] && $emulator "$fw" --help 2>&1 | grep -q -- '--check-config'; then
  for file in excavator-fw.toml paper.toml tuned.toml; do
    if out=$($emulator "$fw" --config "$stage$confdir/$file" --check-config 2>&1); then
      pass "excavator-fw --config $file --check-config"
    else
      printf '%s\n' "$out"
      fail "excavator-fw refuses the installed $file"
    fi
  done
else
  echo "note: excavator-fw has no --check-config; installed configurations not loaded"
fi

if [ $failures -ne 0 ]; then
  echo "$failures check(s) failed"
  exit 1
fi
echo "install layout: all checks passed"
