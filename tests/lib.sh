# Shared by the shell test scripts: source it after setting EXAC, SRC, TMP.
# Makes a fresh TMP, cds into it, and defines check, expect_error and finish.
rm -rf "$TMP" && mkdir -p "$TMP"
cd "$TMP" || exit 1
passed=0
failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*"; }
check() { local what=$1; shift; if "$@"; then ok; else bad "$what"; fi; }
json() { /usr/bin/python3 -c "import json,sys; d=json.load(open('$1')); print($2)"; }

# expect_error CODE PATTERN -- command...: exit code, one stderr line naming the problem.
expect_error() {
  local code=$1 pattern=$2
  shift 3
  "$@" >out.txt 2>err.txt
  local rc=$?
  local lines
  lines=$(wc -l <err.txt)
  if [ "$rc" -ne "$code" ] || [ "$lines" -ne 1 ] || ! grep -qi -- "$pattern" err.txt; then
    bad "expected exit $code and one stderr line matching '$pattern' from: $* (got $rc, $lines lines: $(head -c 300 err.txt))"
  else
    ok
  fi
}

# finish NAME: the summary line and the exit status.
finish() {
  echo "$1: $passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}
