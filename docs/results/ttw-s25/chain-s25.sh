#!/usr/bin/env bash
set -x
cd /work/main
tools/time-to-walk-study.sh table2onplateau 12 1500
tools/without-supervisor-from.sh runs/ttw-table2onplateau-s12 525 runs/ttw-default-s12
tools/time-to-walk-study.sh default 12 1500
echo CHAIN-DONE
