#!/usr/bin/env bash
# Reproduces the table of docs/nnm.md §6: for each seed, a training run of the shipped spec
# (to the first 20-step walk or 300 trials), the baselines with the same preset motion (10
# trials each of `--mode none`, `--mode random` and `--mode biased_random`, the NNM's own
# exploration without learning), and the trained networks reloaded and run 5 times (noise seeds 101–105) without
# learning. Then it prints the table. A seed whose logs are all there is not run again.
#
#   cargo build --release
#   docs/nnm/results.sh                 # seeds 1..5, one at a time, into /tmp/nnm-results
#   SEEDS="1 2 3" JOBS=2 OUT=/tmp/r docs/nnm/results.sh
#   TABLE_ONLY=1 docs/nnm/results.sh    # the table again from the logs already there
set -euo pipefail
cd "$(dirname "$0")/../.."
RNNC=${RNNC:-target/release/rnnc}
SPEC=${SPEC:-circuits/bioloid/walk.toml}
OUT=${OUT:-/tmp/nnm-results}
SEEDS=${SEEDS:-"1 2 3 4 5"}
JOBS=${JOBS:-1}
BASELINE_TRIALS=${BASELINE_TRIALS:-10}
RELOAD_TRIALS=${RELOAD_TRIALS:-5}
mkdir -p "$OUT"

one_seed() {
    local s=$1 t0 t1
    if [ ! -e "$OUT/nnm_s$s.time" ]; then
        t0=$(date +%s.%N)
        nice "$RNNC" nnm "$SPEC" --seed "$s" --out "$OUT/nnm_s$s" > "$OUT/nnm_s$s.txt"
        t1=$(date +%s.%N)
        echo "$t0 $t1" > "$OUT/nnm_s$s.time"
    fi
    for m in none random biased_random; do
        [ -e "$OUT/${m}_s$s.txt" ] && continue
        nice "$RNNC" nnm "$SPEC" --seed "$s" --mode "$m" --trials "$BASELINE_TRIALS" --keep-going \
            --out "$OUT/${m}_s$s" > "$OUT/${m}_s$s.txt.part"
        mv "$OUT/${m}_s$s.txt.part" "$OUT/${m}_s$s.txt"
    done
    if [ ! -e "$OUT/reload_s$s.txt" ]; then
        # Seed 100 + N: noise seeds that no training trial used.
        nice "$RNNC" nnm "$SPEC" --seed "$((100 + s))" --networks "$OUT/nnm_s$s.networks.json" --no-learn \
            --trials "$RELOAD_TRIALS" --keep-going \
            --out "$OUT/reload_s$s" > "$OUT/reload_s$s.txt.part"
        mv "$OUT/reload_s$s.txt.part" "$OUT/reload_s$s.txt"
    fi
}
export -f one_seed
export RNNC SPEC OUT BASELINE_TRIALS RELOAD_TRIALS

if [ -z "${TABLE_ONLY:-}" ]; then
    printf '%s\n' $SEEDS | xargs -P "$JOBS" -I{} bash -c 'one_seed {}'
fi

python3 - "$OUT" $SEEDS <<'PY'
import json, statistics, sys
out, seeds = sys.argv[1], sys.argv[2:]
def log(name):
    try:
        return [json.loads(l) for l in open(f"{out}/{name}.jsonl")]
    except FileNotFoundError:
        return []
def mean(xs):
    return sum(xs) / len(xs) if xs else float("nan")
rows, firsts, walls, finals = [], [], [], []
print("| seed | trials to first 20-step walk | steps/trial, learning (mean over the run) | last trial | `none` (mean, max) | `random` (mean, max) | `biased_random` (mean, max) | reloaded, no learning | neurons at the end | wall time of the run |")
print("|---|---|---|---|---|---|---|---|---|---|")
for s in seeds:
    nnm, none, rnd, rel = log(f"nnm_s{s}"), log(f"none_s{s}"), log(f"random_s{s}"), log(f"reload_s{s}")
    brnd = log(f"biased_random_s{s}")
    if not nnm:
        print(f"| {s} | (not run) |"); continue
    first = next((r["trial"] + 1 for r in nnm if r["steps"] >= 20), None)
    firsts.append(first)
    try:
        t0, t1 = map(float, open(f"{out}/nnm_s{s}.time").read().split())
        wall = t1 - t0
    except (FileNotFoundError, ValueError):
        wall = float("nan")
    walls.append(wall)
    neurons = nnm[-1]["neurons"]
    finals.append(neurons)
    st = lambda rs: f"{mean([r['steps'] for r in rs]):.2f}, {max([r['steps'] for r in rs], default=0)}" if rs else "—"
    print(f"| {s} | {first if first else 'none in ' + str(len(nnm))} | {mean([r['steps'] for r in nnm]):.2f} | {nnm[-1]['steps']} "
          f"| {st(none)} | {st(rnd)} | {st(brnd)} | {', '.join(str(r['steps']) + (' (fell)' if r['fell'] else '') for r in rel) or '—'} "
          f"| {sum(neurons.values())} | {wall:.0f} s ({sum(r['wall_s'] for r in nnm):.0f} s in trials) |")
ok = [f for f in firsts if f]
if ok:
    print(f"\ntrials to the first 20-step walk: median {statistics.median(ok)}, range {min(ok)}–{max(ok)} "
          f"({len(ok)} of {len(firsts)} seeds reached it)")
if finals:
    print("\nneurons per controller at the end of each run:")
    names = sorted(finals[0])
    print("| seed | " + " | ".join(names) + " | all |")
    print("|---|" + "---|" * (len(names) + 1))
    for s, n in zip(seeds, finals):
        print(f"| {s} | " + " | ".join(str(n[k]) for k in names) + f" | {sum(n.values())} |")
    print("\nneurons (all controllers) after each trial:")
    for s in seeds:
        nnm = log(f"nnm_s{s}")
        print(f"seed {s}: " + " ".join(str(sum(r["neurons"].values())) for r in nnm))
PY
