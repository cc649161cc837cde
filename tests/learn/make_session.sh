#!/bin/sh
# ctest fixture for the learn tests: 30 neutral performer sentences through clean, normalize and
# align (the chain a user runs), and OUT-expressions: 12 sentences x 4 expressions. make_session.sh
# BIN_DIR OUT
set -eu
bin="$1"; out="$2"
rm -rf "$out" "$out.work"
"$bin/facemo-fixture" --quiet --out "$out.work/raw" --sentences 30 --seed 21 --no-video --expressions neutral >/dev/null
for take in "$out.work/raw"/s*_*; do
  "$bin/facemo-clean" --quiet "$take" -o "$out.work/clean/$(basename "$take")" >/dev/null
done
# One head frame for the session (docs/normalize.md): every take onto the first take's.
for take in "$out.work/clean"/s*_*; do
  "$bin/facemo-normalize" --quiet "$take" --reference "$out.work/clean/s001_neutral" \
    -o "$out.work/norm/$(basename "$take")" >/dev/null
done
"$bin/facemo-align" --quiet --session "$out.work/norm" -o "$out" --corrections festival >/dev/null
rm -rf "$out.work"

# 12 sentences x 4 expressions for the expression space, one head frame for the whole session.
expr="$out-expressions"
rm -rf "$expr" "$expr.work"
"$bin/facemo-fixture" --quiet --out "$expr.work/raw" --sentences 12 --first-sentence 30 --seed 22 --no-video >/dev/null
for take in "$expr.work/raw"/s*_*; do
  "$bin/facemo-clean" --quiet "$take" -o "$expr.work/clean/$(basename "$take")" >/dev/null
done
for take in "$expr.work/clean"/s*_*; do
  "$bin/facemo-normalize" --quiet "$take" --reference "$expr.work/clean/s031_neutral" \
    -o "$expr.work/norm/$(basename "$take")" >/dev/null
done
"$bin/facemo-align" --quiet --session "$expr.work/norm" -o "$expr" --corrections festival >/dev/null
rm -rf "$expr.work"
