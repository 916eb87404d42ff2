# Sourced by scripts/start and scripts/test: installs what the project needs on a
# fresh Debian machine (system packages, then a virtual environment in .venv) and
# activates that environment. Every step is skipped when already done.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"

# Debian packages: libusb for open3d's import; PostgreSQL for the server tests (each test
# session starts its own throw-away cluster).
APT_PACKAGES=(libusb-1.0-0 postgresql)

install_debian_packages() {
    local missing=()
    for pkg in "$@"; do
        dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" \
            || missing+=("$pkg")
    done
    if ((${#missing[@]})); then
        echo "==> installing Debian packages: ${missing[*]}"
        local sudo=""
        [ "$(id -u)" -eq 0 ] || sudo="sudo"
        $sudo apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
            "${missing[@]}" >/dev/null
    fi
}

install_python_env() {
    local extras="$1"
    if [ ! -x "$VENV/bin/python" ]; then
        echo "==> creating virtual environment in .venv"
        python3.11 -m venv "$VENV" 2>/dev/null || python3 -m venv "$VENV"
    fi
    # Reinstall only when the dependency list changed.
    local stamp="$VENV/.installed-$extras"
    local digest
    digest="$(sha256sum "$ROOT/pyproject.toml" | cut -d' ' -f1)"
    if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$digest" ]; then
        echo "==> installing Python packages ($extras)"
        local log="$VENV/pip-install.log"
        if ! { "$VENV/bin/pip" install --upgrade pip &&
               "$VENV/bin/pip" install -e "$ROOT[$extras]"; } >"$log" 2>&1; then
            grep -v "is neither a file nor a directory" "$log" | tail -40 >&2
            echo "pip install failed; the whole log is in $log" >&2
            exit 1
        fi
        echo "$digest" >"$stamp"
    fi
    # shellcheck disable=SC1091
    source "$VENV/bin/activate"
}
