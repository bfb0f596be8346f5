#!/usr/bin/env bash
# The screenshots of docs/robots.md §8: HOAP-1's walk (circuits/hoap1/walk_order4.rnn, 60 s) with
# its CPG and sway neurons probed, its --plot page and its --replay page, photographed in
# headless Chromium, plus the Bioloid's falling ankle reflex (circuits/bioloid/reflex.rnn).
#
#   scripts/robot_screenshots.sh            # writes docs/img/walk_plot.png, walk_replay.png, reflex_plot.png
#
# RNNC names the binary (default: target/release/rnnc, built if missing); CHROMIUM the browser.
set -euo pipefail
cd "$(dirname "$0")/.."
rnnc=${RNNC:-target/release/rnnc}
[ -x "$rnnc" ] || cargo build --release
chromium=${CHROMIUM:-chromium}
out=docs/img
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$out"

shoot() { # shoot URL PNG WIDTH HEIGHT: a picture at 0.6 of the page's pixels (small files)
  "$chromium" --headless --no-sandbox --disable-gpu --hide-scrollbars --no-first-run \
    --user-data-dir="$work/profile" --proxy-server=127.0.0.1:9 --proxy-bypass-list='<-loopback>' \
    --force-device-scale-factor=0.6 --virtual-time-budget=4000 --window-size="$3,$4" \
    --screenshot="$2" "$1" 2>/dev/null
}
svg_height() { sed -n 's/^<svg width="[0-9]*" height="\([0-9]*\)".*/\1/p' "$1" | head -1; }

"$rnnc" run circuits/hoap1/walk_order4.rnn --robot hoap1 --duration 60 \
  --probe 'cpg.y1' --probe 'leg.y1' --probe side --probe fb \
  --plot "$work/walk.svg" --replay "$work/walk.html" --replay-fps 20 >/dev/null
shoot "file://$work/walk.svg" "$out/walk_plot.png" 1400 "$(svg_height "$work/walk.svg")"
shoot "file://$work/walk.html#view=persp&cam=chase&t=58" "$out/walk_replay.png" 1400 900

"$rnnc" run circuits/bioloid/reflex.rnn --robot bioloid --duration 6 --probe 'reflex.*' \
  --plot "$work/reflex.svg" >/dev/null
shoot "file://$work/reflex.svg" "$out/reflex_plot.png" 1400 "$(svg_height "$work/reflex.svg")"
ls -l "$out"
