#!/usr/bin/env bash
# Seed 001's last step (docs/seed001.md §5): a trained LSTM or GRU walker runs FREE on biped12,
# from the first row of a test sequence, one cell step per gait sample (timeStep = 0.06 s).
#
#     circuits/seed001/robot.sh lstm|gru [RNNC RUN OPTIONS...]     # from any directory
#
# 1. Makes the data set (rnnc walk --data target/seed001/data) and trains the model
#    (rnnc train circuits/seed001/KIND.toml) when their outputs are missing.
# 2. Runs circuits/seed001/KIND_robot.rnn on biped12 with target/seed001/KIND/trained.npz: one
#    control tick per gait sample (1/0.06 Hz, 60 physics steps a tick) and one Euler step of
#    exactly dt = 0.06 per tick, so every delay is an exact unit delay, as in training. `prev`
#    starts at the first row of target/seed001/data/test/ (its first file, or SEQ=NAME.csv).
#    Writes metrics.json, run.csv, replay.html and plot.svg into target/seed001/robot_KIND/.
#    DURATION=S sets the simulated time (default 20 s); extra arguments go to `rnnc run`.
#
# `RNNC=path/to/rnnc` picks the binary (default: `cargo run --release --quiet --`).
set -euo pipefail

kind=${1:?usage: robot.sh lstm|gru [RNNC RUN OPTIONS...]}
shift
case $kind in lstm | gru) ;; *) echo "robot.sh: the model is lstm or gru, not $kind" >&2; exit 1 ;; esac
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cd "$root"
if [ -n "${RNNC:-}" ]; then run=("$RNNC"); else run=(cargo run --release --quiet --); fi
data=target/seed001/data
[ -d "$data/test" ] || "${run[@]}" walk --data "$data"
weights=target/seed001/$kind/trained.npz
[ -f "$weights" ] || "${run[@]}" train "circuits/seed001/$kind.toml"
seq=${SEQ:-$(ls "$data/test" | head -n 1)}
# The sequence's first row as the initial `prev` (columns: t, then the 12 joints in order).
sets=()
IFS=, read -r -a row < <(sed -n 2p "$data/test/$seq")
for j in $(seq 0 11); do sets+=(--set "prev[$j]=${row[$((j + 1))]}"); done
out=target/seed001/robot_$kind
mkdir -p "$out"
"${run[@]}" run "circuits/seed001/${kind}_robot.rnn" --robot biped12 --weights "$weights" "${sets[@]}" \
    --method euler --dt 0.06 --control-rate 16.666666666666668 --physics-rate 1000 \
    --duration "${DURATION:-20}" --metrics "$out/metrics.json" --out "$out/run.csv" \
    --replay "$out/replay.html" --plot "$out/plot.svg" "$@"
echo "robot.sh: $seq's first row, free running; wrote $out/{metrics.json,run.csv,replay.html,plot.svg}" >&2
