#!/usr/bin/env bash
# One-command setup: Debian packages, the Python 3.11 venv (.venv) and the Rasa venv (.venv-rasa).
# Idempotent: each venv carries a stamp of the hash of what it was installed from, and is
# reinstalled only when that hash changes.
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(libusb-1.0-0 libgomp1 espeak-ng sox graphviz libportaudio2 chromium)

log() { printf '[setup] %s\n' "$*"; }

ensure_debian_packages() {
    command -v dpkg-query >/dev/null 2>&1 || { log "not a Debian system: make sure ${APT_PACKAGES[*]} are installed"; return 0; }
    local missing=()
    for pkg in "${APT_PACKAGES[@]}"; do
        dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
    done
    [ ${#missing[@]} -eq 0 ] && return 0
    if [ "$(id -u)" -ne 0 ]; then
        log "missing Debian packages: ${missing[*]}"
        log "run as root:  sudo apt-get update && sudo apt-get install -y ${missing[*]}"
        exit 1
    fi
    log "installing Debian packages: ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
}

find_python() {  # $1 = minor version, e.g. 3.11
    local candidate
    for candidate in "$(pyenv root 2>/dev/null)/versions/$1"*/bin/python "$(command -v "python$1" || true)"; do
        [ -x "$candidate" ] && "$candidate" -c "import sys; assert sys.version_info[:2] == tuple(map(int, '$1'.split('.')))" 2>/dev/null \
            && { echo "$candidate"; return 0; }
    done
    if [ "$1" = 3.11 ] && python3 -c "import sys; assert sys.version_info[:2] == (3, 11)" 2>/dev/null; then
        command -v python3; return 0
    fi
    return 1
}

stamp_of() { cat "$@" | sha256sum | cut -d' ' -f1; }

# What each installed venv takes on disk (measured; torch's CUDA libraries are most of .venv). A full
# disk would otherwise end the setup deep inside pip, after minutes.
declare -A VENV_GB=([.venv]=9 [.venv-rasa]=3)

ensure_disk_space() {  # $1 = venv dir about to be installed
    local free_gb; free_gb=$(( $(df -Pk . | awk 'NR == 2 {print $4}') / 1048576 ))
    if [ "$free_gb" -lt "${VENV_GB[$1]}" ]; then
        log "not enough disk space for $1: it needs about ${VENV_GB[$1]} GB, $free_gb GB are free here"
        exit 1
    fi
}

ensure_venv() {  # $1 = venv dir, $2 = python, $3.. = files hashed into the stamp; returns 1 when it must be (re)installed
    local dir=$1 python=$2; shift 2
    local want; want=$(stamp_of "$@")
    if [ -f "$dir/.stamp" ] && [ "$(cat "$dir/.stamp")" = "$want" ]; then
        return 0
    fi
    log "creating $dir with $python"
    rm -rf "$dir"
    ensure_disk_space "$dir"
    "$python" -m venv "$dir"
    "$dir/bin/python" -m pip install -q --upgrade pip==24.3.1
    return 1
}

# pip's byte-compilation of every installed module (~33,000 files, about a minute of CPU) is
# skipped: Python compiles, and caches, only the modules that are imported, on first import.
PIP_INSTALL=(-m pip install -q --no-compile)

ensure_rasa_venv() {
    if PY310=$(find_python 3.10); then
        if ! ensure_venv .venv-rasa "$PY310" requirements-rasa.txt; then
            log "installing Rasa into .venv-rasa (a few minutes, once)"
            .venv-rasa/bin/python "${PIP_INSTALL[@]}" -r requirements-rasa.txt
            stamp_of requirements-rasa.txt > .venv-rasa/.stamp
            log ".venv-rasa ready"
        fi
    else
        log "Python 3.10 not found: the Rasa NLU backend will report itself unavailable (the builtin backend is used)"
    fi
}

ensure_debian_packages

PY311=$(find_python 3.11) || { log "Python 3.11 not found (pyenv or python3.11 on PATH)"; exit 1; }
# The two venvs are independent and each pip uses about one core: on a fresh machine they are
# installed side by side, which takes about as long as the larger one alone.
ensure_rasa_venv &
rasa_setup=$!
if ! ensure_venv .venv "$PY311" requirements.txt; then
    .venv/bin/python "${PIP_INSTALL[@]}" -r requirements.txt
    stamp_of requirements.txt > .venv/.stamp
    log ".venv ready"
fi
# The project itself, editable; redone (in seconds) only when pyproject.toml changes.
if [ "$(cat .venv/.package-stamp 2>/dev/null)" != "$(stamp_of pyproject.toml)" ]; then
    # compat mode: a .pth with the checkout on sys.path, so packages added later import too
    .venv/bin/python -m pip install -q --no-deps --no-build-isolation -e . --config-settings editable_mode=compat
    stamp_of pyproject.toml > .venv/.package-stamp
fi

wait "$rasa_setup" || { log ".venv-rasa setup failed"; exit 1; }
