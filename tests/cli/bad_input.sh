#!/usr/bin/env bash
# Issue 2's bad input: every case must exit with status 2, print exactly one line on stderr that
# names the offending file, key or value, and leave no output file (nor a *.tmp* file) behind.
set -euo pipefail
: "${CRNFRAC:?set CRNFRAC to the crnfrac binary}"
py=/usr/bin/python3
failures=0

# expect_bad NAME NEEDLE OUTPUT -- ARGS...: run crnfrac ARGS; NEEDLE must appear in the one
# stderr line; OUTPUT (or "-") must not exist afterwards.
expect_bad() {
  local name=$1 needle=$2 output=$3
  shift 4
  local status=0
  "$CRNFRAC" "$@" >stdout.txt 2>stderr.txt || status=$?
  local lines
  lines=$(wc -l <stderr.txt)
  local problem=""
  [[ $status == 2 ]] || problem+=" exit status $status (want 2);"
  [[ $lines == 1 ]] || problem+=" $lines stderr lines (want 1);"
  grep -qF -- "$needle" stderr.txt || problem+=" stderr does not name '$needle';"
  [[ $output == - || ! -e $output ]] || problem+=" output $output left behind;"
  if compgen -G "*.tmp*" >/dev/null; then problem+=" temporary file left: $(echo *.tmp*);"; fi
  if [[ -n $problem ]]; then
    echo "FAIL $name:$problem"
    sed 's/^/    stderr: /' stderr.txt
    failures=$((failures + 1))
    rm -f ./*.tmp*
  else
    echo "ok   $name: $(cat stderr.txt)"
  fi
}

# A small LAMMPS data file; $1 = extra header lines, $2 = Atoms body, $3 = Bonds body.
data_file() {
  local bonds
  bonds=$(printf '%s' "$3" | grep -c . || true)
  printf 'test\n\n%s atoms\n%s bonds\n%s0 10 xlo xhi\n0 10 ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms # angle\n\n%s\n' \
    "$(printf '%s' "$2" | grep -c .)" "$bonds" "$1" "$2"
  if ((bonds)); then printf '\nBonds\n\n%s\n' "$3"; fi
}

atoms5=$'1 1 1 1 1 0\n2 1 1 2 1 0\n3 1 1 1 2 0\n4 1 1 0 1 0\n5 1 1 1 0 0'

"$CRNFRAC" lattice --width 8 --length 4 --periodic-y -o good.h5 >/dev/null
mkdir -p a_directory
echo "plain text, not HDF5" >notes.txt
"$py" - <<'EOF'
import h5py, shutil
with h5py.File("plain.h5", "w") as f:
    f["data"] = [1.0, 2.0]
shutil.copy("good.h5", "nobonds.h5")
with h5py.File("nobonds.h5", "a") as f:
    del f["/connectivity/bonds"]
EOF
data_file "" "$atoms5" $'1 1 1 2\n2 1 1 9' >missing_atom.data
data_file "" "$atoms5" $'1 1 1 2\n2 1 1 3\n3 1 1 4\n4 1 1 5' >four_bonds.data
data_file "" "$atoms5" "" | sed 's/^5 atoms/6 atoms/' >wrong_count.data
data_file "" "${atoms5/2 1 1 2 1 0/2 1 1 2.x 1 0}" "" >malformed.data
data_file "" "$atoms5" "" | sed '/Atoms/,$d' >no_atoms.data
data_file $'1.5 0 0 xy xz yz\n' "$atoms5" "" >tilted.data
data_file "" "$atoms5" $'1 1 1 2\n2 1 3 3' >self_bond.data
data_file "" "$atoms5" $'1 1 1 2\n2 1 2 1' >double_bond.data

# Missing and unreadable files.
expect_bad "missing sample" missing.h5 - -- energy missing.h5
expect_bad "missing data file" missing.data out.h5 -- import missing.data -o out.h5
expect_bad "directory as sample" a_directory out.data -- export a_directory -o out.data
expect_bad "directory as data file" a_directory out.h5 -- import a_directory -o out.h5
expect_bad "text file as sample" notes.txt out.data -- export notes.txt -o out.data
expect_bad "text file as sample (forces)" notes.txt forces.txt -- energy notes.txt --forces forces.txt
if [[ $(id -u) != 0 ]]; then  # root reads a chmod 000 file anyway
  cp good.h5 locked.h5 && chmod 000 locked.h5
  expect_bad "unreadable sample" locked.h5 out.data -- export locked.h5 -o out.data
fi

# HDF5 files without the H5MD layout.
expect_bad "HDF5 without /h5md" plain.h5 out.data -- export plain.h5 -o out.data
expect_bad "H5MD sample without bonds" "nobonds.h5" out.data -- export nobonds.h5 -o out.data
grep -q . <("$CRNFRAC" energy nobonds.h5 2>&1 | grep -F connectivity/bonds) ||
  { echo "FAIL: the missing-bonds message does not name /connectivity/bonds"; failures=$((failures + 1)); }

# LAMMPS data files: line numbers and atom IDs named.
expect_bad "bond to a missing atom" "missing_atom.data:20: bond 2 names atom 9" out.h5 -- import missing_atom.data -o out.h5
expect_bad "atom with 4 bonds" "four_bonds.data:22: atom 1 has more than 3 bonds" out.h5 -- import four_bonds.data -o out.h5
expect_bad "atom count mismatch" "wrong_count.data:9: the header says 6 atoms" out.h5 -- import wrong_count.data -o out.h5
expect_bad "malformed number" "malformed.data:12: malformed number '2.x'" out.h5 -- import malformed.data -o out.h5
expect_bad "no Atoms section" "no_atoms.data: no Atoms section" out.h5 -- import no_atoms.data -o out.h5
expect_bad "triclinic box" "tilted.data:5: triclinic" out.h5 -- import tilted.data -o out.h5
expect_bad "self bond" "self_bond.data:20: bond 2 joins atom 3 to itself" out.h5 -- import self_bond.data -o out.h5
expect_bad "duplicate bond" "double_bond.data:20: bond 2 joins atoms 2 and 1 again (as on line 19)" out.h5 -- \
  import double_bond.data -o out.h5

# Outputs that cannot be written.
"$CRNFRAC" export good.h5 -o good.data >/dev/null
expect_bad "export into a missing directory" no_such_dir/out.data - -- export good.h5 -o no_such_dir/out.data
expect_bad "import into a missing directory" no_such_dir/out.h5 - -- import good.data -o no_such_dir/out.h5

# Non-positive sizes, unknown options and subcommands.
expect_bad "zero width" "--width: must be > 0, got 0" out.h5 -- lattice --width 0 -o out.h5
expect_bad "negative length" "--length: must be > 0, got -3" out.h5 -- lattice --length -3 -o out.h5
expect_bad "unknown option" "--bogus" - -- energy good.h5 --bogus
expect_bad "unknown subcommand" frobnicate - -- frobnicate
expect_bad "export without -o" "--output" - -- export good.h5
"$CRNFRAC" lattice --width 42 --length 64 -o strip.h5 >/dev/null
expect_bad "unknown PETSc solver type" "PETSc options -res_*: rejected: Unable to find requested KSP type nosuchsolver" - -- \
  resistance strip.h5 --cut-length 20 --petsc-options "-res_ksp_type nosuchsolver"
expect_bad "bench strip beyond the strips" "bench --strip 2/2: the strip must be R/P with 0 <= R < P" - -- \
  bench --width 8 --length 16 --strip 2/2

if ((failures)); then
  echo "$failures bad-input case(s) failed"
  exit 1
fi
echo "all bad-input cases pass"
