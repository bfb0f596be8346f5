#!/usr/bin/env bash
# Seed 001's last step (docs/seed001.md §5): a trained LSTM or GRU walker drives biped12. The
# analytic walker starts the walk (its settle and ramp-up, with the walk parameters of a test
# sequence); at `handover` (8.7 s) the cell takes over and runs FREE, one cell step per gait
# sample (timeStep = 0.06 s), every input its own last output.
#
#     circuits/seed001/robot.sh lstm|gru [RNNC RUN OPTIONS...]     # from any directory
#
# 1. Makes the data set (rnnc walk --data target/seed001/data) and trains the model
#    (rnnc train circuits/seed001/KIND.toml) when their outputs are missing.
# 2. Writes the walker's goals with the parameters of a test sequence (its row in index.csv;
#    the first test file, or SEQ=NAME.csv) by `rnnc walk --goals`.
# 3. Runs circuits/seed001/KIND_robot.rnn on biped12 with target/seed001/KIND/trained.npz and
#    those goals as `--inputs`: one control tick per gait sample (1/0.06 Hz, 60 physics steps a
#    tick, each goal moving linearly to the next over them, `--interpolate-goals`, as the
#    walker's own servos do) and one Euler step of exactly dt = 0.06 per tick, so every delay is
#    an exact unit delay, as in training. The servos get armature 0.001 kg·m², which biped12
#    needs to carry a walk at all (docs/walk.md §6; ARMATURE=A to change it). `prev` starts at
#    the sequence's first row, which the cell reads only with `--set handover=0` (the cell alone
#    from the first tick).
#    Writes goals.csv, metrics.json, run.csv, replay.html and plot.svg into
#    target/seed001/robot_KIND/. DURATION=S sets the simulated time (default 20 s); extra
#    arguments go to `rnnc run`.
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
# Its walk parameters: index.csv's columns 5 on (after id, walk, split and file).
IFS=, read -r -a names < <(head -n 1 "$data/index.csv")
IFS=, read -r -a values < <(grep -F ",test/$seq," "$data/index.csv")
[ ${#values[@]} -eq ${#names[@]} ] || { echo "robot.sh: $seq is not a test sequence of $data/index.csv" >&2; exit 1; }
walk_sets=()
for ((k = 4; k < ${#names[@]}; k++)); do walk_sets+=(--set "${names[$k]}=${values[$k]}"); done
out=target/seed001/robot_$kind
mkdir -p "$out"
duration=${DURATION:-20}
"${run[@]}" walk --goals "$out/goals.csv" "${walk_sets[@]}" --duration "$duration"
"${run[@]}" run "circuits/seed001/${kind}_robot.rnn" --robot biped12 --weights "$weights" "${sets[@]}" \
    --inputs "$out/goals.csv" --armature "${ARMATURE:-0.001}" --interpolate-goals \
    --method euler --dt 0.06 --control-rate 16.666666666666668 --physics-rate 1000 \
    --duration "$duration" --metrics "$out/metrics.json" --out "$out/run.csv" \
    --replay "$out/replay.html" --plot "$out/plot.svg" "$@"
echo "robot.sh: the walker with $seq's parameters, then the cell free running; wrote $out/{goals.csv,metrics.json,run.csv,replay.html,plot.svg}" >&2
