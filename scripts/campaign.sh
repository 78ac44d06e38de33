#!/usr/bin/env bash
# Run a queue of the benchmark campaigns' runs, one after the other, each from a clone at the commit its committed
# runs in docs/results record, so a run started again on a fresh machine repeats them (runs are deterministic).
#   bash scripts/campaign.sh RUN...
# RUN is FIGURE/LEARNER/SEED:
#   lever/LEARNER/SEED      Figure 3 under the paper protocol (5000 episodes); LEARNER random|binary|ivf|weighted
#   clipped/LEARNER/SEED    its ablation with clipped TD3 targets (--clip-targets on), binary|weighted
#   door/LEARNER/SEED       Door under the paper protocol (5000 episodes)
#   slide/LEARNER/SEED      Slide under the paper protocol (10000 episodes)
#   ant/LEARNER/SEED        Figure 5: DSC on the Ant Medium Maze (1000 episodes); binary|ivf|weighted
#   fourrooms/LEARNER-OPTIMISM/SEED   Figures 2 and 9 (300 sweeps); e.g. ivf-competence, binary-none
#   montezuma/LEARNER-OPTIMISM/SEED   Figures 2 and 9 on Montezuma's first screen, symbolic (50 sweeps)
# Campaigns live in CAMPAIGNS (default ~/campaign) outside the work tree: fig3/ (lever, door, slide; clipped in
# fig3/runs_clipped), fig5/, fig2/ and fig2b/ (FourRooms in runs/, Montezuma in runs_montezuma/; fig2 holds the
# two runs begun before the faster heads), each with its clone in src/. One queue per core, for example:
#   nohup setsid nice -n 5 bash scripts/campaign.sh lever/ivf/2 lever/random/2 >> ~/campaign/core0.log 2>&1 &
# A finished run is skipped and one under way resumes from its last checkpoint (the sweeps do both); then
# `bash scripts/collect_campaigns.sh` copies their small files into docs/results.
# Bash reads a script as it runs it, so an edit to this file would reach a queue under way (hours long) at a
# shifted offset; the braces make bash parse all of it first, and the exit stops it reading on.
{
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
campaigns=${CAMPAIGNS:-$HOME/campaign}
python=${PYTHON:-$root/.venv/bin/python}
usage="usage: campaign.sh RUN... with RUN lever|clipped|door|slide|ant|fourrooms|montezuma/LEARNER/SEED (see the header)"

clone() {  # clone DIR COMMIT: the campaign's source at COMMIT in DIR/src, made once
  local dir=$1 commit=$2
  if [ ! -d "$dir/src/.git" ]; then
    mkdir -p "$dir"
    git clone --quiet "$root" "$dir/src"
    git -C "$dir/src" checkout --quiet "$commit"
  fi
  local head
  head=$(git -C "$dir/src" rev-parse HEAD)
  if [ "${head:0:7}" != "${commit:0:7}" ]; then
    echo "campaign.sh: $dir/src is at ${head:0:7}, not $commit; move it away to start that campaign again" >&2
    exit 2
  fi
}

# Check the whole queue before running any of it: a typo in its last run should not surface hours later.
for run in "$@"; do
  IFS=/ read -r figure learner seed <<< "$run"
  case "$figure/$learner" in
    lever/random | lever/binary | lever/ivf | lever/weighted | clipped/binary | clipped/weighted | \
      door/random | door/binary | door/weighted | slide/random | slide/binary | slide/weighted | \
      ant/binary | ant/ivf | ant/weighted | \
      fourrooms/binary-none | fourrooms/ivf-none | fourrooms/ivf-competence | fourrooms/weighted-none | \
      fourrooms/weighted-competence | montezuma/binary-none | montezuma/ivf-none | montezuma/ivf-competence | \
      montezuma/weighted-none | montezuma/weighted-competence) ;;
    *) echo "campaign.sh: no run $run; $usage" >&2; exit 2 ;;
  esac
  [[ "$seed" =~ ^[0-9]+$ ]] || { echo "campaign.sh: seed of $run is not a whole number; $usage" >&2; exit 2; }
done
[ $# -gt 0 ] || { echo "$usage" >&2; exit 2; }
[ -x "$python" ] || { echo "campaign.sh: no $python; run scripts/setup.sh first" >&2; exit 2; }

for run in "$@"; do
  IFS=/ read -r figure learner seed <<< "$run"
  echo "$(date -u +%FT%TZ) campaign.sh: $run"
  case "$figure" in
    lever | clipped | door | slide)
      dir=$campaigns/fig3
      clone "$dir" da5208d
      # The paper protocol's per-seed sets as committed (the sweep would make the same ones, a few seconds each).
      mkdir -p "$dir/runs/candidates" "$dir/runs_clipped/candidates"
      for set in "$root"/docs/results/manipulation/fig3/candidates/*.npz; do
        for into in "$dir/runs/candidates" "$dir/runs_clipped/candidates"; do
          [ -f "$into/$(basename "$set")" ] || cp "$set" "$into/"
        done
      done
      task=$figure out=runs episodes=5000 extra=()
      [ "$figure" = clipped ] && { task=lever out=runs_clipped extra=(--clip-targets on); }
      [ "$figure" = slide ] && episodes=10000
      (cd "$dir" && PYTHONPATH=$dir/src MUJOCO_GL=osmesa "$python" -m grasp_affordance sweep \
        --protocol paper --tasks "$task" --learners "$learner" --optimism default --seeds "$seed" \
        --episodes "$episodes" --out "$out" --workers 1 "${extra[@]}") ;;
    ant)
      dir=$campaigns/fig5
      clone "$dir" 6d3d031
      (cd "$dir" && PYTHONPATH=$dir/src MUJOCO_GL=osmesa "$python" -m hrl dsc-sweep --env antmaze-medium \
        --initiations "$learner" --seeds "$seed" --episodes 1000 --out runs --workers 1) ;;
    fourrooms | montezuma)
      # The two runs committed from 7922461 go on from it. The others run from 5445d0c in fig2b: its compiled
      # heads between Rainbow's and the IVF's products (same updates to float rounding) take 1.1-1.2x less time
      # a step and a sweep (docs/bench.md, 2026-12-25).
      dir=$campaigns/fig2b commit=5445d0c
      case "$figure/$learner/$seed" in
        fourrooms/ivf-none/0 | fourrooms/ivf-competence/0) dir=$campaigns/fig2 commit=7922461 ;;
      esac
      clone "$dir" "$commit"
      # The committed FourRooms runs ran on AVX2 kernels: on an AVX-512 CPU torch's default kernels round the
      # first sweep's losses differently (3.1630 against 3.1641), and with avx2 pinned the sweep repeats them.
      # Montezuma's budget: its first sweep (485 pairs executed, all under gestation) took 31,216 Rainbow updates,
      # 3.8 TFLOP or about 150 s at 26 GFLOP/s; later sweeps admit fewer, so 50 sweeps are at most 2 h at the floor.
      env=(--env fourrooms --episodes 300 --out runs)
      [ "$figure" = montezuma ] && env=(--env montezuma --obs symbolic --episodes 50 --out runs_montezuma)
      (cd "$dir" && ATEN_CPU_CAPABILITY=avx2 PYTHONPATH=$dir/src "$python" -m hrl sweep "${env[@]}" \
        --learners "${learner%-*}" --optimism "${learner#*-}" --seeds "$seed" --workers 1) ;;
  esac
done
exit
}
