# Sourced by setup.sh and test.sh. ccache (found by CMakeLists.txt) keys
# objects on paths relative to the repo root (CCACHE_BASEDIR) and keeps its
# cache outside the clone, so a fresh clone of the same sources, as CI makes,
# compiles from the cache.
export CCACHE_BASEDIR="$PWD"
export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/calica-ccache}"
export CCACHE_MAXSIZE="${CCACHE_MAXSIZE:-8G}"
export CCACHE_NOHASHDIR=1
