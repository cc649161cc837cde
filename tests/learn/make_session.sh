#!/bin/sh
# ctest fixture for the learn tests: 30 neutral performer sentences through clean, normalize and
# align (the chain a user runs). make_session.sh BIN_DIR OUT
set -eu
bin="$1"; out="$2"
rm -rf "$out" "$out.work"
"$bin/facemo-fixture" --quiet --out "$out.work/raw" --sentences 30 --seed 21 --no-video --expressions neutral >/dev/null
for take in "$out.work/raw"/s*_*; do
  name="$(basename "$take")"
  "$bin/facemo-clean" --quiet "$take" -o "$out.work/clean/$name" >/dev/null
  "$bin/facemo-normalize" --quiet "$out.work/clean/$name" -o "$out.work/norm/$name" >/dev/null
done
"$bin/facemo-align" --quiet --session "$out.work/norm" -o "$out" --corrections festival >/dev/null
rm -rf "$out.work"
