#!/bin/bash
# interleaved new-process detections: before (worktree) vs after (main); warm caches
MESH=${MESH:-/work/shared/meshes/bunny.obj}; AN=${AN:-surface}; REPS=${REPS:-4}
run() { # $1 label $2 src $3 cache
  local t0=$(date +%s.%N)
  local out=$(cd /tmp && JAXMARK_CACHE_DIR=$3 PYTHONPATH=$2 /work/main/.venv/bin/python -m jaxmark detect $MESH --key "bench key 0" --analysis $AN --timings 2>&1 | grep -v Warn)
  local t1=$(date +%s.%N)
  echo "{\"label\": \"$1\", \"analysis\": \"$AN\", \"mesh\": \"$(basename $MESH)\", \"wall_s\": $(echo "$t1 - $t0" | bc), \"load1\": $(cut -d' ' -f1 /proc/loadavg), \"verdict\": \"$(echo "$out" | head -1 | cut -c1-60)\", \"timings\": $(echo "$out" | grep 'jaxmark timings' | sed 's/jaxmark timings: //')}"
}
run uncompressed ${TREE:-/work/p23/unz} /tmp/jmc_u_$AN > /dev/null; run compressed /work/main /tmp/jmc_z_$AN > /dev/null
run uncompressed ${TREE:-/work/p23/unz} /tmp/jmc_u_$AN > /dev/null; run compressed /work/main /tmp/jmc_z_$AN > /dev/null
for i in $(seq $REPS); do run uncompressed ${TREE:-/work/p23/unz} /tmp/jmc_u_$AN; run compressed /work/main /tmp/jmc_z_$AN; done
