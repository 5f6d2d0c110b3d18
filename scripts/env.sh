# Sourced by the other scripts: where builds are cached, so that fresh clones (and CI) reuse
# them. Override with CARGO_TARGET_DIR.
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/fallgen/target}
export PATH="$HOME/.cargo/bin:$PATH"
repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo_root"
