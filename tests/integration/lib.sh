# Shared helpers of the integration tests (sourced). $BIN is the folder with the binaries.
set -u
PY=/usr/bin/python3
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
CFG=$ROOT/tests/integration/configs
fail() { echo "FAIL: $*" >&2; exit 1; }
json_get() { $PY -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval('d'+sys.argv[2]))" "$1" "$2"; }
