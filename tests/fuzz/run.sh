#!/usr/bin/env bash
# Builds the libFuzzer targets with clang++ in build-fuzz and runs each for N seconds (default
# 20) from a seed corpus of valid encodings. Usage: tests/fuzz/run.sh [SECONDS] [TARGET...]
# Environment: JOBS (ninja -j, default 2), HEADTRACK_FUZZ_WERROR=OFF to build other people's
# code without -Werror when clang warns where GCC does not.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="$root/build-fuzz"
seconds="${1:-20}"
shift || true
werror="${HEADTRACK_FUZZ_WERROR:-ON}"

cmake -S "$root" -B "$build" -G Ninja \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined,fuzzer-no-link -fno-omit-frame-pointer" \
  -DHEADTRACK_FUZZ=ON -DHEADTRACK_FUZZ_WERROR="$werror" >/dev/null

# Targets registered with headtrack_fuzz() (tests/fuzz/CMakeLists.txt) unless named here.
if [ "$#" -gt 0 ]; then
  targets=("$@")
else
  mapfile -t targets < <(ninja -C "$build" -t targets all | sed -n 's/^\(fuzz_[a-z0-9_]*\): phony$/\1/p' | grep -v '^fuzz_all$\|^fuzz_make_seeds$' | sort -u)
fi
ninja -C "$build" -j "${JOBS:-2}" fuzz_make_seeds "${targets[@]}"

corpus="$build/fuzz-corpus"
"$build/fuzz/fuzz_make_seeds" "$corpus"
status=0
for t in "${targets[@]}"; do
  mkdir -p "$corpus/$t" "$build/fuzz-artifacts/$t"
  echo "== $t: ${seconds}s"
  if ! "$build/fuzz/$t" -max_total_time="$seconds" -max_len=4096 -print_final_stats=1 \
        -artifact_prefix="$build/fuzz-artifacts/$t/" "$corpus/$t" 2>"$build/fuzz-$t.log"; then
    echo "!! $t failed, see $build/fuzz-$t.log and $build/fuzz-artifacts/$t/"
    tail -30 "$build/fuzz-$t.log"
    status=1
  else
    grep -E 'stat::number_of_executed_units|stat::new_units_added' "$build/fuzz-$t.log" | tr '\n' ' '
    echo
  fi
done
exit $status
