# Sourced by the command-line test scripts: `check NAME EXPECTED_EXIT PATTERN -- command...` runs
# the command, and counts it passed when it exits with EXPECTED_EXIT and (unless PATTERN is empty)
# its output matches the extended regular expression PATTERN. The caller prints
# "$passed passed, $failed failed" at the end.
passed=0
failed=0
check() {
  local name=$1 expected=$2 pattern=$3
  shift 4
  local out rc
  out=$("$@" 2>&1)
  rc=$?
  if [[ $rc -ne $expected ]]; then
    echo "FAIL $name: exit $rc, expected $expected"; echo "$out" | tail -5; failed=$((failed + 1))
  elif [[ -n "$pattern" ]] && ! grep -qE -- "$pattern" <<<"$out"; then
    echo "FAIL $name: output lacks /$pattern/"; echo "$out" | tail -5; failed=$((failed + 1))
  else
    echo "ok   $name"; passed=$((passed + 1))
  fi
}
