# Sourced by the scripts: where caches and builds live. Override any of these
# in the environment. Nothing here is inside the clone except the build tree.
here=${here:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}
export MAS_CACHE=${MAS_CACHE:-$HOME/.cache/epuck-mas}
export MAS_VENV=${MAS_VENV:-$MAS_CACHE/venv}
export MAS_BUILD=${MAS_BUILD:-$here/build}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$MAS_CACHE/cargo-target}
export PIP_CACHE_DIR=${PIP_CACHE_DIR:-$MAS_CACHE/pip}
export MAS_FIRMWARE_LIB=${MAS_FIRMWARE_LIB:-$here/firmware/epuck_dspic/build/host/libepuck_fw_host.so}
export PATH="$MAS_VENV/bin:$PATH"
# This clone's Python packages first (the venv's .pth points at the clone that last ran set-up).
export PYTHONPATH="$here/protocol/python:$here/host/state_server:$here/host/tracking_bridge:$here/sim/hil_stub:$here/sim/batch:$here/tools/mas:$MAS_BUILD/python${PYTHONPATH:+:$PYTHONPATH}"
