#!/usr/bin/env bash
# Copy the campaigns' small files into docs/results, never checkpoints or replay, and mark unfinished runs.
#   bash scripts/collect_campaigns.sh [CAMPAIGNS]     (default: ~/campaign: fig3/, fig5/, dsc/, dsc_step/, fig2/, fig2b/)
# fig3 (Lever, paper protocol): config.json, metrics.csv, eval.csv, summary.json and the per-seed candidate sets;
# its Door and Slide runs into manipulation/fig3_door_slide, its clipped ablation (runs_clipped) into fig3_clipped.
# fig5 (DSC on the ant, 1000 episodes): config.json, metrics.csv, summary.json (its binary s0 is the gate run taken on
# to 1000, committed apart as docs/results/dsc/antmaze_d4rl_binary_s0_1000).
# dsc_step (the DSC gate with one TD3 update per env step): the same files, beside the gate run it compares with
# (its executions.csv: docs/results/dsc/gate_readings.py SOURCE DEST).
# dsc (the gate taken on from 300 to 1000, then 2000 episodes): the same files, beside the 300-episode gate; the
# 1000-episode folder from the copy kept when it finished 1000 (~/campaign/dsc/at1000), the 2000 one as it goes.
# fig2 and fig2b (FourRooms at the paper's schedule in runs/, symbolic Montezuma in runs_montezuma/): config.json,
# metrics.csv, summary.json and the first and last initiation snapshots (the early and late panels `python -m hrl
# fig11` draws), into docs/results/fourrooms and docs/results/montezuma.
# A run without summary.json gets a PARTIAL file saying how far it got on the day this ran.
set -euo pipefail
campaigns=${1:-$HOME/campaign}
root=$(cd "$(dirname "$0")/.." && pwd)
today=$(date -u +%F)

committed_is_longer() {  # committed_is_longer RUN DEST: the committed copy has more rows than the run
  [ -f "$1/metrics.csv" ] && [ -f "$2/metrics.csv" ] && [ "$(wc -l < "$1/metrics.csv")" -lt "$(wc -l < "$2/metrics.csv")" ]
}

copy_run() {  # copy_run RUN DEST TOTAL FILES...
  local run=$1 dest=$2 total=$3; shift 3
  # A run started again on a fresh machine repeats the committed one: keep the longer copy until it passes it.
  if committed_is_longer "$run" "$dest"; then
    echo "collect: $(basename "$run") kept as committed ($(($(wc -l < "$dest/metrics.csv") - 1)) episodes, the run has $(($(wc -l < "$run/metrics.csv") - 1)))"
    return
  fi
  mkdir -p "$dest"
  for f in "$@"; do [ -f "$run/$f" ] && cp "$run/$f" "$dest/"; done
  if [ -f "$run/summary.json" ]; then
    rm -f "$dest/PARTIAL"
  else  # a finished run taken on to a larger budget drops its summary: so does its copy
    rm -f "$dest/summary.json"
    echo "partial: $(($(wc -l < "$dest/metrics.csv") - 1)) of $total episodes when collected in the session of $today; the campaign goes on from its checkpoints" > "$dest/PARTIAL"
  fi
}

if [ -d "$campaigns/fig3/runs" ]; then
  dst=$root/docs/results/manipulation/fig3
  mkdir -p "$dst/candidates"
  cp "$campaigns"/fig3/runs/candidates/*.npz "$dst/candidates/"
  for r in "$campaigns"/fig3/runs/lever_*; do
    copy_run "$r" "$dst/$(basename "$r")" 5000 config.json metrics.csv eval.csv summary.json
  done
  for r in "$campaigns"/fig3/runs/door_* "$campaigns"/fig3/runs/slide_*; do
    [ -d "$r" ] || continue
    total=5000; [[ "$(basename "$r")" == slide_* ]] && total=10000
    copy_run "$r" "$root/docs/results/manipulation/fig3_door_slide/$(basename "$r")" "$total" \
      config.json metrics.csv eval.csv summary.json
  done
  for r in "$campaigns"/fig3/runs_clipped/lever_*; do
    [ -d "$r" ] || continue
    copy_run "$r" "$root/docs/results/manipulation/fig3_clipped/$(basename "$r")" 5000 \
      config.json metrics.csv eval.csv summary.json
  done
fi
if [ -d "$campaigns/fig5/runs" ]; then
  for r in "$campaigns"/fig5/runs/antmaze-medium_*; do
    [ "$(basename "$r")" = antmaze-medium_binary_s0 ] && continue  # docs/results/dsc/antmaze_d4rl_binary_s0
    copy_run "$r" "$root/docs/results/dsc/fig5/$(basename "$r")" 1000 config.json metrics.csv summary.json
  done
fi
gate=$campaigns/dsc/runs/gate_binary_s0
gate_rows=0
[ -f "$gate/metrics.csv" ] && gate_rows=$(($(wc -l < "$gate/metrics.csv") - 1))
if [ -f "$campaigns/dsc/at1000/summary.json" ]; then  # the gate's files as it finished 1000, kept by after_gate.sh
  copy_run "$campaigns/dsc/at1000" "$root/docs/results/dsc/antmaze_d4rl_binary_s0_1000" 1000 \
    config.json metrics.csv summary.json
elif [ "$gate_rows" -gt 300 ]; then
  copy_run "$gate" "$root/docs/results/dsc/antmaze_d4rl_binary_s0_1000" 1000 config.json metrics.csv summary.json
fi
if [ "$gate_rows" -gt 1000 ]; then
  copy_run "$gate" "$root/docs/results/dsc/antmaze_d4rl_binary_s0_2000" 2000 config.json metrics.csv summary.json
fi
if [ -d "$campaigns/dsc_step/runs/gate_binary_step_s0" ]; then
  copy_run "$campaigns/dsc_step/runs/gate_binary_step_s0" "$root/docs/results/dsc/antmaze_d4rl_binary_step_s0" 300 \
    config.json metrics.csv summary.json
fi
for r in "$campaigns"/fig2{,b}/runs/fourrooms_* "$campaigns"/fig2{,b}/runs_montezuma/montezuma_*; do
  [ -d "$r" ] || continue
  name=$(basename "$r")
  dest=$root/docs/results/${name%%_*}/$name total=300
  [[ "$name" == montezuma_* ]] && total=50
  copy_run "$r" "$dest" "$total" config.json metrics.csv summary.json
  committed_is_longer "$r" "$dest" && continue  # its snapshots stay those of the committed rows
  snapshots=$(ls "$r"/initiation/ep_*.npz 2>/dev/null | sed -n '1p;$p' | sort -u)
  if [ -n "$snapshots" ]; then
    rm -rf "$dest/initiation"; mkdir -p "$dest/initiation"; cp $snapshots "$dest/initiation/"
  fi
done
