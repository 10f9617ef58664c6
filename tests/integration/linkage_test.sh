#!/usr/bin/env bash
# Each process links only the rooms it uses (docs/architecture.md section 1): the shared libraries each
# binary needs directly (its ELF NEEDED entries), against the libraries it must not need.
set -euo pipefail
bin=$1
fail=0
needed() { readelf -d "$bin/$1" | sed -n 's/.*Shared library: \[\(.*\)\]/\1/p'; }
forbid() {  # forbid PROCESS PATTERN WHY
  if needed "$1" | grep -Eq "$2"; then
    echo "FAIL: $1 links $(needed "$1" | grep -E "$2" | tr '\n' ' ')($3)"
    fail=1
  else
    echo "ok: $1 does not link $2"
  fi
}
require() {  # require PROCESS PATTERN: proves the check sees real NEEDED entries
  if needed "$1" | grep -Eq "$2"; then echo "ok: $1 links $2"; else echo "FAIL: $1 does not link $2"; fail=1; fi
}
forbid amb-link 'sundials|slicot|lapack|blas|hdf5|matio' "the cable needs no solver, numerics or log"
forbid amb-shore 'sundials|hdf5' "the shore constructs no plant and writes no log"
forbid amb-monitor 'sundials|slicot|lapack|blas|matio' "the monitor simulates and designs nothing"
forbid amb-rig 'hdf5|slicot' "the rig writes no log and designs nothing"
forbid amb-shore 'comedi' "only the rig drives hardware"
forbid amb-link 'comedi' "only the rig drives hardware"
forbid amb-monitor 'comedi' "only the rig drives hardware"
require amb-rig 'sundials_cvode'
require amb-rig 'sundials_sunlinsolklu'
require amb-rig 'comedi'
require amb-shore 'slicot'
require amb-monitor 'hdf5'
require amb-link 'fastrtps'
exit $fail
