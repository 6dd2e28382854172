#!/usr/bin/env bash
# Outputs that must not be written, checked before any work: a device or a directory as the
# target, an output that is one of the inputs (by name, another path or a hard link), a missing
# folder; a run file given where a sample is expected; standard output that cannot be written;
# memory exhaustion. Each is one error line, exit 2, and leaves every file as it was.
source "$(dirname "$0")/expect.bash"
py=/usr/bin/python3

"$CRNFRAC" lattice --width 42 --length 64 -o strip.h5 >/dev/null
"$CRNFRAC" lattice --width 8 --length 16 --periodic-y -o torus.h5 >/dev/null
"$CRNFRAC" export torus.h5 -o torus.data >/dev/null
mkdir -p a_directory
printf 'sample = "strip.h5"\ndelta = 10.0\nsteps = 4\nsnapshot_every = 2\n' >deck.toml
printf '[lattice]\nwidth = 24\nlength = 16\n' >crn.toml
sums() { md5sum strip.h5 torus.h5 torus.data deck.toml crn.toml; }
before=$(sums)

# A character device stays a device (a /dev/null stand-in: the write-then-rename would replace it).
mknod fake_null c 1 3 2>/dev/null || cp -a /dev/null fake_null 2>/dev/null || true
if [[ -c fake_null ]]; then
  expect_bad "-o a character device" "fake_null: cannot write: it exists and is not a regular file" - -- \
    "$CRNFRAC" lattice --width 8 --length 8 -o fake_null
  check "the device is still a device" test -c fake_null
fi
expect_bad "-o a directory" "a_directory: cannot write: it exists and is not a regular file (a directory)" - -- \
  "$CRNFRAC" export torus.h5 -o a_directory

# Output = input, by the same name, another path and a hard link.
ln -f torus.h5 torus_link.h5
expect_bad "export over its input" "the output is the input torus.h5" - -- "$CRNFRAC" export torus.h5 -o torus.h5
expect_bad "energy --forces over its input" "the output is the input torus.h5" - -- \
  "$CRNFRAC" energy torus.h5 --forces ./torus.h5
expect_bad "import over its input" "the output is the input torus.data" - -- "$CRNFRAC" import torus.data -o torus.data
expect_bad "export over a hard link of its input" "the output is the input torus.h5" - -- \
  "$CRNFRAC" export torus.h5 -o torus_link.h5
expect_bad "generate over its deck" "the output is the input crn.toml" - -- "$CRNFRAC" generate crn.toml -q -o crn.toml
expect_bad "generate checkpoint over its deck" "the output is the input crn.toml" - -- \
  "$CRNFRAC" generate crn.toml -q -o crn.h5 --checkpoint crn.toml
expect_bad "fracture over its sample" "the output is the input strip.h5" - -- \
  "${mpirun2[@]}" "$CRNFRAC" fracture deck.toml -o strip.h5
expect_bad "fracture over its deck" "the output is the input deck.toml" - -- \
  "${mpirun2[@]}" "$CRNFRAC" fracture deck.toml -o deck.toml
check "no input was touched" test "$before" == "$(sums)"

# Output folders checked before the work starts (each of these would run first, then fail).
SECONDS=0
expect_bad "fracture -o an existing directory" "a_directory: cannot write" - -- \
  "${mpirun2[@]}" "$CRNFRAC" fracture deck.toml --set steps=100000 -o a_directory
expect_bad "fracture into a missing folder" "the folder no_such_dir does not exist" - -- \
  "$CRNFRAC" fracture deck.toml --set steps=100000 -o no_such_dir/run.h5
expect_bad "generate --checkpoint into a missing folder" "the folder missing/dir does not exist" crn.h5 -- \
  "$CRNFRAC" generate crn.toml -q -o crn.h5 --checkpoint missing/dir/x
check "refused before the work (took ${SECONDS} s)" test "$SECONDS" -lt 30

# A run file is not a sample: every sample reader says so in one line.
"$CRNFRAC" fracture deck.toml -o run.h5 2>/dev/null
expect_bad "energy of a run file" "run.h5: is a run file of crnfrac fracture" - -- "$CRNFRAC" energy run.h5
expect_bad "rings of a run file" "run.h5: is a run file" - -- "$CRNFRAC" rings run.h5
expect_bad "fracture sample = run file" "run.h5: is a run file" - -- \
  "${mpirun2[@]}" "$CRNFRAC" fracture deck.toml --set sample=run.h5 -o run2.h5
printf 'sample = "strip.h5"\ntorus = "run.h5"\ndelta = 10.0\nsteps = 2\n' >torus_run.toml
expect_bad "fracture torus = run file" "run.h5: is a run file" - -- \
  "$CRNFRAC" fracture torus_run.toml -o run2.h5

# Standard output that cannot be written is an error, not a silent success.
status=0
"$CRNFRAC" rings torus.h5 --json >/dev/full 2>stderr.txt || status=$?
check "rings --json > /dev/full exits 2 ($(cat stderr.txt))" test "$status" == 2
status=0
"$CRNFRAC" energy torus.h5 >/dev/full 2>stderr.txt || status=$?
check "energy > /dev/full exits 2 ($(cat stderr.txt))" test "$status" == 2

# Memory exhaustion: a clear message, no internal error, no temporary file. (An address-space
# limit; the sanitizer build reserves terabytes of address space and is left out.)
if [[ -z ${CRNFRAC_SANITIZE:-} ]]; then
  expect_bad "out of memory" "out of memory" big.h5 -- \
    bash -c 'ulimit -v 600000 && exec "$0" lattice --width 20000 --length 20000 -o big.h5' "$CRNFRAC"
fi
finish
