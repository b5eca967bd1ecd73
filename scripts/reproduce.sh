#!/usr/bin/env bash
# Reproduce the paper: the five cases and the no-compensation baseline through the node graph
# with recording (a bag, figures and a summary each), the Table IV sweep in four variants
# (E_t indexing paper/held x elitism off/on), case 2's noise with 0.1 % and 1 % on f_n
# (5 seeds each), every learner compared on the same runs (frictionga compare), and under
# every compensation law beside the frictionless plant (frictionga compare --law), the GA study
# (frictionga sweep ga-study: 10,000 runs of the paper's GA over its settings, 200 of the
# learners), every learner against the native plant, LuGre friction and MuJoCo (frictionga
# sweep plants), every learner under every law on every plant beside its frictionless run
# (frictionga compare --group plants), a free-running graph and every learner x law x loop delay
# (frictionga compare --delay, with that graph's delays as one more column), the regression
# learners under five sensor noise levels (frictionga compare --noise all), then
# docs/results.md from those outputs.
#
#   scripts/reproduce.sh [OUTDIR]      (default runs/reproduce; it must not exist yet)
set -euo pipefail
export FRICTIONGA_EXTRAS=${FRICTIONGA_EXTRAS:-ros,all}  # the sweeps and the MuJoCo plant
source "$(dirname "$0")/env.sh"
cd "$FRICTIONGA_ROOT"
out=${1:-runs/reproduce}
if [ -e "$out" ]; then echo "reproduce: $out exists already; choose a new OUTDIR" >&2; exit 2; fi
mkdir -p "$out/logs"
cases=(no_compensation case1 case2 case3 case4 case5)
i=0
for c in "${cases[@]}"; do
  i=$((i + 1))
  echo "[$i/${#cases[@]}] $c through the node graph" >&2
  log=$out/logs/$c.log
  scripts/run_case.sh "$c" "$out/$c" 0 >"$log" 2>&1 || { cat "$log" >&2; exit 1; }
  grep -E "Table IV|position error" "$log" | sed 's/^/      /' >&2 || true
done
for v in "paper false" "held false" "paper true" "held true"; do
  set -- $v
  name=$1_$([ "$2" = true ] && echo elite || echo noelite)
  echo "Table IV sweep: fitness_indexing=$1 elitism=$2" >&2
  frictionga sweep table-iv --no-progress --out "$out/table_iv/$name" --set fitness_indexing=$1 --set elitism=$2 \
    | grep -E "runs with|largest|median|run now in" | sed 's/^/      /' >&2
done
for fn in 0.001 0.01; do
  echo "Case 2 noise with noise_f_n = $fn, seeds 1-5" >&2
  frictionga sweep table-iv --no-progress --out "$out/table_iv/noise_fn_$fn" --mu 0.5 --sigma-per-mu 4 \
    --set noise_x1=0.001 --set noise_x1dot=0.005 --set noise_f_n=$fn | grep -E "run now in" | sed 's/^/      /' >&2
done
echo "Learners compared (frictionga compare)" >&2
frictionga compare --out "$out/compare" 2>/dev/null | grep -E "runs in" | sed 's/^/      /' >&2
echo "Compensation laws: every learner under every law (frictionga compare --law)" >&2
frictionga compare --out "$out/compensation" --group table_iv --group cases --group noise_f_n --group ratio \
  --law measured,desired,blend,smooth --no-progress 2>/dev/null | grep -E "runs in" | sed 's/^/      /' >&2
echo "The GA over its settings, and the learners over Table IV (frictionga sweep ga-study, 10,200 runs)" >&2
frictionga sweep ga-study --out "$out/study" --no-progress | grep -E "run now in" | sed 's/^/      /' >&2
echo "Every learner against three plants (frictionga sweep plants, 1,200 runs)" >&2
frictionga sweep plants --out "$out/plants" --no-progress | grep -E "run now in" | sed 's/^/      /' >&2
echo "Every learner under every law on every plant (frictionga compare --group plants)" >&2
frictionga compare --out "$out/compensation_plants" --group plants --law measured,desired,blend,smooth \
  --no-progress 2>/dev/null | grep -E "runs in" | sed 's/^/      /' >&2
echo "Loop delay: a free-running graph's delays, then every learner x law x delay (frictionga compare --delay)" >&2
scripts/run_case.sh recommended "$out/free_running" 0 -- -p free_running:=true -p assumed_delay:=0.002 \
  >"$out/logs/free_running.log" 2>&1 || { cat "$out/logs/free_running.log" >&2; exit 1; }
frictionga replay "$out/free_running/bag" --trace "$out/free_running/delays.txt" | sed 's/^/      /' >&2
frictionga compare --out "$out/delay" --group cases --law measured,desired --delay 0,0.5,1,2,3,5,10 \
  --delay-trace "$out/free_running/delays.txt" --set predictor=smith --set learner_torque=measured \
  --no-progress 2>/dev/null | grep -E "runs in" | sed 's/^/      /' >&2
echo "Sensor noise: the regression learners x five noise levels (frictionga compare --noise all)" >&2
frictionga compare --out "$out/noise" --noise all --no-progress 2>/dev/null | grep -E "runs in" | sed 's/^/      /' >&2
frictionga results "$out" --out docs/results.md
