#!/usr/bin/env bash
# Held-out seeds of the plateau rule, after chain-s25 (seed 12). No new run starts after $STOP_AT.
set -x
cd /work/main
STOP_AT=${STOP_AT:-05:40}
while kill -0 17629 2>/dev/null; do sleep 20; done
export BIN=runs/bin/afrl-s25
for SEED in 13 14 15 16 17 18; do
  [ "$(date -u +%H:%M)" \< "$STOP_AT" ] || { echo "past $STOP_AT, no seed $SEED"; break; }
  tools/time-to-walk-study.sh table2onplateau $SEED 1500
  FROM=$(python3 -c "
import json
rows=[json.loads(l) for l in open('runs/time-to-walk-study.jsonl') if json.loads(l)['run']=='ttw-table2onplateau-s$SEED']
s=rows[-1]['supervisor']['supervised_from']
print('' if s is None else s-1)")
  if [ -n "$FROM" ]; then
    [ "$(date -u +%H:%M)" \< "$STOP_AT" ] || { echo "past $STOP_AT, no default of seed $SEED"; break; }
    tools/without-supervisor-from.sh runs/ttw-table2onplateau-s$SEED $FROM runs/ttw-default-s$SEED
    tools/time-to-walk-study.sh default $SEED 1500
  fi
done
echo CHAIN2-DONE
