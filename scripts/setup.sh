#!/usr/bin/env bash
# Installs everything mitsuba-algebraic needs on a fresh Debian/Ubuntu machine, into the project
# virtualenv .venv (Debian's own python3 is "externally managed", PEP 668: pip refuses to install
# into it, so nothing is installed outside .venv):
#  - python3-venv where `python3 -m venv` cannot bootstrap pip (Debian ships it separately);
#  - a libLLVM >= 16 for Dr.Jit's LLVM backend (libLLVM 15 crashes with "Cannot select ... fmaximum");
#    Dr.Jit picks the newest libLLVM it finds, so installing Debian's libllvm19 is enough;
#  - this package with its pinned Mitsuba/Dr.Jit and the dev extras (pip install -e .[dev]).
# Idempotent: a second run reinstalls only when pyproject.toml changed.
set -euo pipefail
cd "$(dirname "$0")/.."

SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
APT_UPDATED=""
apt_install() {
    command -v apt-get >/dev/null 2>&1 || { echo "setup: need $* but there is no apt-get; install it by hand" >&2; exit 1; }
    echo "setup: installing $* (Debian packages)"
    [ -n "$APT_UPDATED" ] || { $SUDO apt-get update -qq; APT_UPDATED=1; }
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "$@" >/dev/null
}

have_llvm() {
    local f v
    for f in /usr/lib/x86_64-linux-gnu/libLLVM*.so* /usr/lib/aarch64-linux-gnu/libLLVM*.so* /usr/lib/llvm-*/lib/libLLVM*.so*; do
        [ -e "$f" ] || continue
        v=$(basename "$f" | sed -E 's/^libLLVM-?([0-9]+).*/\1/')
        [[ "$v" =~ ^[0-9]+$ ]] && [ "$v" -ge 16 ] && return 0
    done
    return 1
}

if [ -z "${DRJIT_LIBLLVM_PATH:-}" ] && ! have_llvm; then
    apt_install libllvm19
fi

if [ ! -x .venv/bin/python ]; then
    if ! python3 -c "import ensurepip, venv" >/dev/null 2>&1; then
        apt_install python3-venv
    fi
    echo "setup: creating the project virtualenv .venv"
    python3 -m venv .venv
fi

stamp=.venv/.mitsuba-algebraic-installed
want=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ] || ! .venv/bin/python -c "import mitsuba_algebraic" >/dev/null 2>&1; then
    echo "setup: installing mitsuba-algebraic and its pinned dependencies into .venv"
    .venv/bin/python -m pip install -q --disable-pip-version-check -e ".[dev]"
    echo "$want" > "$stamp"
fi
