#!/usr/bin/env bash
# Builds every libFuzzer target test/fuzz/fuzz_<name>.c against all of lib/
# with ASan + UBSan and runs it for FUZZ_RUNS executions from its seed corpus
# test/fuzz/corpus/<name>/. Exit status non-zero on any crash or sanitizer report.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
runs=${FUZZ_RUNS:-1000000}
out="$top/build/fuzz"
mkdir -p "$out"
incs=()
for d in "$top"/lib/*/src; do incs+=(-I "$d"); done
mapfile -t libsrcs < <(find "$top/lib" -name '*.c' | sort)
mapfile -t targets < <(find "$top/test/fuzz" -maxdepth 1 -name 'fuzz_*.c' | sort)
if [ ${#targets[@]} -eq 0 ]; then
    echo "fuzz: no targets in test/fuzz/" >&2
    exit 1
fi
for t in "${targets[@]}"; do
    name=$(basename "$t" .c); name=${name#fuzz_}
    bin="$out/fuzz_$name"
    clang -std=c99 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
        "${incs[@]}" "$t" "${libsrcs[@]}" -o "$bin" -lm -lmbedcrypto
    corpus="$top/test/fuzz/corpus/$name"
    work="$out/corpus_$name"
    mkdir -p "$work"
    echo "fuzz: $name for $runs runs (seeds: ${corpus#"$top/"})"
    # -close_fd_mask=1 silences the target's stdout; reports still go to stderr.
    "$bin" -runs="$runs" -max_len=2048 -print_final_stats=1 -close_fd_mask=1 \
        -artifact_prefix="$out/crash_${name}_" "$work" "$corpus" 2>"$out/$name.log" || {
        tail -40 "$out/$name.log"; echo "fuzz: $name FOUND A CRASH (log: build/fuzz/$name.log)"; exit 1; }
    grep -E "stat::number_of_executed_units|Done [0-9]+ runs" "$out/$name.log" | tr '\n' ' '; echo
done
echo "fuzz: ${#targets[@]} target(s), no crash"
