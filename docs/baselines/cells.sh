#!/bin/bash
# Every cell of docs/BASELINES.md, one `mjsat run --json` each: bash docs/baselines/cells.sh OUT.jsonl
cd "$(dirname "$0")/../.."
export OPENBLAS_NUM_THREADS=1
out=${1:-cells.jsonl}; : > $out
for plant in fe mujoco; do
 for sc in nominal uncertainty noise saturation sensor_noise; do
  for c in ${CONTROLLERS:-lyapunov deepc lqg mpc oracle spc}; do
   if [ $c = oracle ]; then args="--spec docs/baselines/mpc_oracle.json"; else args="--controller $c"; fi
   r=$(${PYTHON:-python} -m mjsat run --plant $plant --scenario $sc $args --json 2>cell_err.txt)
   if [ $? -ne 0 ]; then r="{\"error\": $(python3 -c 'import json,sys;print(json.dumps(open("cell_err.txt").read().strip()))')}"; fi
   echo "{\"plant\":\"$plant\",\"scenario\":\"$sc\",\"name\":\"$c\",\"args\":\"$args\",\"out\":$r}" >> $out
  done
 done
done
rm -f cell_err.txt
