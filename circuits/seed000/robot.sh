#!/usr/bin/env bash
# Seed 000's last step (docs/learn.md §15, "Driving a robot"): the trained τ = 1 circuit (RNN3)
# runs FREE, each input driven by its own prediction, and its ten joint angles drive biped12's
# position servos (the PD layer: goal → torque kp (goal − q) − kd q̇, docs/robots.md §4).
#
#     circuits/seed000/robot.sh [RNNC RUN OPTIONS...]      # from any directory
#
# 1. Trains RNN3 if target/seed000/rnn3/trained.rnn is missing (`rnnc train circuits/seed000/rnn3.toml`).
# 2. Writes target/seed000/robot/rnn3_robot.rnn: the trained `rnn3` with its delays' eps made a
#    param `row` (default 1, so `--method euler --dt 1` still runs it as trained), and the circuit
#    `rnn3_robot` below, which instantiates it with row = one data row in seconds, feeds every
#    `next_*` back into its input and maps the angles to the robot's joints.
# 3. Runs it on biped12 with one control tick per data row (85.1 Hz, 12 physics steps a tick) and
#    one Euler step of exactly `row` per tick, so every delay is an exact unit delay, as in training.
#    Writes metrics.json, run.csv, replay.html and plot.svg beside the circuit. `DURATION=S` sets
#    the simulated time (default 20 s), `ROBOT=hoap1` the robot (its leg joints have biped12's
#    names); extra arguments go to `rnnc run`.
#
#     circuits/seed000/robot.sh --compose IN.rnn OUT.rnn   # only step 2, from any RNN3 file
#
# `RNNC=path/to/rnnc` picks the binary (default: `cargo run --release --quiet --`).
# The trained circuit is derived from the GPL-3.0 gait data (docs/learn.md §12), so it and
# everything made from it stay under target/, never committed.
set -euo pipefail

# One data row: 1 % of the mean gait cycle, 1 / (cadence 0.851 strides/s × 100) s
# (gait::Split::step_seconds, docs/learn.md §12 "Time base"), written as the f64 it is so that
# the circuit's eps and `--dt` are the same number.
ROW=0.011750881316098707
CONTROL_RATE=85.1
PHYSICS_RATE=1021.2

compose() {
    local in=$1 out=$2 tmp
    tmp="$out.tmp.$$"
    # The delayed neurons of the generated circuits are exactly the `var NAME(1) = 0;` lines.
    awk '
        $0 == "circuit rnn3 {" {
            print
            print "    // Added by circuits/seed000/robot.sh: the eps of the delays, one data row (1: a step of 1)."
            print "    param row = 1;"
            next
        }
        /^    var [a-z0-9_]*\(1\) = 0;$/ { sub(/\(1\) = 0;$/, "(row) = 0;") }
        { print }
    ' "$in" >"$tmp"
    local n
    n=$(grep -c '^    var [a-z0-9_]*(row) = 0;$' "$tmp" || true)
    if [ "$n" != 20 ] || ! grep -q '^    param row = 1;$' "$tmp"; then
        echo "robot.sh: $in is not an RNN3 circuit (found $n of its 20 delayed neurons)" >&2
        rm -f "$tmp"
        return 1
    fi
    cat >>"$tmp" <<EOF

// Free running and the joint map (circuits/seed000/robot.sh; docs/learn.md §15).
// Every input of the network is its own prediction: no algebraic loop, since next_* reads the
// delayed hidden state. The motors are biped12's position servos (goal angles in radians).
// Human (Plug-in Gait) to robot (docs/robots.md §1 axes): hip pitch = -hip flexion (negative
// brings the thigh forward), knee = knee flexion, ankle pitch = -dorsiflexion (positive points
// the toes down); hip roll = +adduction on the right, -adduction on the left (positive moves the
// leg to the left); the ankle's internal rotation about the shank goes to the hip yaw, the
// leg's only joint about a vertical axis (+ on the right, - on the left: internal rotation turns
// the toes inwards); the ankle roll, which the data do not give, keeps the sole parallel to
// the pelvis (ankle roll = -hip roll).
circuit rnn3_robot {
    param row = $ROW;
    inst net = rnn3(row = row);
    net.r_hip_flex := net.next_r_hip_flex;
    net.r_hip_add := net.next_r_hip_add;
    net.r_knee_flex := net.next_r_knee_flex;
    net.r_ankle_dorsi := net.next_r_ankle_dorsi;
    net.r_ankle_rot := net.next_r_ankle_rot;
    net.l_hip_flex := net.next_l_hip_flex;
    net.l_hip_add := net.next_l_hip_add;
    net.l_knee_flex := net.next_l_knee_flex;
    net.l_ankle_dorsi := net.next_l_ankle_dorsi;
    net.l_ankle_rot := net.next_l_ankle_rot;
    output r_hip_pitch(0);
    r_hip_pitch := -net.next_r_hip_flex;
    output r_hip_roll(0);
    r_hip_roll := net.next_r_hip_add;
    output r_hip_yaw(0);
    r_hip_yaw := net.next_r_ankle_rot;
    output r_knee(0);
    r_knee := net.next_r_knee_flex;
    output r_ankle_pitch(0);
    r_ankle_pitch := -net.next_r_ankle_dorsi;
    output r_ankle_roll(0);
    r_ankle_roll := -r_hip_roll;
    output l_hip_pitch(0);
    l_hip_pitch := -net.next_l_hip_flex;
    output l_hip_roll(0);
    l_hip_roll := -net.next_l_hip_add;
    output l_hip_yaw(0);
    l_hip_yaw := -net.next_l_ankle_rot;
    output l_knee(0);
    l_knee := net.next_l_knee_flex;
    output l_ankle_pitch(0);
    l_ankle_pitch := -net.next_l_ankle_dorsi;
    output l_ankle_roll(0);
    l_ankle_roll := -l_hip_roll;
}
EOF
    mv "$tmp" "$out"
}

if [ "${1:-}" = --compose ]; then
    [ $# = 3 ] || { echo "usage: robot.sh --compose IN.rnn OUT.rnn" >&2; exit 2; }
    compose "$2" "$3"
    exit 0
fi

cd "$(dirname "$0")/../.."
read -r -a rnnc <<<"${RNNC:-cargo run --release --quiet --}"
trained=target/seed000/rnn3/trained.rnn
dir=target/seed000/robot
if [ ! -f "$trained" ]; then
    "${rnnc[@]}" train circuits/seed000/rnn3.toml
fi
mkdir -p "$dir"
compose "$trained" "$dir/rnn3_robot.rnn"
echo "wrote $dir/rnn3_robot.rnn" >&2
"${rnnc[@]}" run "$dir/rnn3_robot.rnn" --robot "${ROBOT:-biped12}" \
    --control-rate "$CONTROL_RATE" --physics-rate "$PHYSICS_RATE" --method euler --dt "$ROW" \
    --duration "${DURATION:-20}" --metrics "$dir/metrics.json" --out "$dir/run.csv" \
    --replay "$dir/replay.html" --plot "$dir/plot.svg" "$@"
