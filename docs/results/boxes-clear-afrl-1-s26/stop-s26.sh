#!/usr/bin/env bash
# Stops the continuation of boxes-clear-afrl-1 at 08:50 UTC (SIGINT: afrl saves a checkpoint).
while [ "$(date -u +%H%M)" -lt 0850 ]; do sleep 30; done
kill -INT 23202
