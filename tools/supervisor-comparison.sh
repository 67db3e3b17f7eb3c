#!/bin/bash
# Supervisor from iteration 0 next to fixed-weight PPO, flat, same seed and budget.
cd /work/main
B=target/release/afrl
N=150
$B train --run-name sup-cmp-fixed --set train.iterations=$N --set train.save_interval=50 --quiet > runs/sup-cmp-fixed.log 2>&1
$B train --run-name sup-cmp-table2 --set train.iterations=$N --set train.save_interval=50 --set method.supervisor.enabled=true --quiet > runs/sup-cmp-table2.log 2>&1
$B train --run-name sup-cmp-relax --set train.iterations=$N --set train.save_interval=50 --set method.supervisor.enabled=true --set method.supervisor.variant=relax-stagnant --quiet > runs/sup-cmp-relax.log 2>&1
$B train --run-name sup-cmp-raw --set train.iterations=$N --set train.save_interval=50 --set method.supervisor.enabled=true --set method.supervisor.noise_vibration_per_std2=0 --quiet > runs/sup-cmp-raw.log 2>&1
echo done > runs/sup-cmp.done
