# Sourced by scripts/start and scripts/test: installs what the project needs on a
# fresh Debian machine (system packages, then a virtual environment in .venv) and
# activates that environment. Every step is skipped when already done.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"

WEBAPP="$ROOT/webapp"

# Debian packages: libusb for open3d's import; PostgreSQL for the server tests (each test
# session starts its own throw-away cluster); Chromium for the browser tests.
APT_PACKAGES=(libusb-1.0-0 postgresql)
TEST_APT_PACKAGES=(chromium chromium-driver)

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

# The project with the extras given, e.g. "server,dev" (the platform and the test tools).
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

# The editor's npm packages, exactly as webapp/package-lock.json pins them (Node.js 20+).
install_node_packages() {
    if ! command -v npm >/dev/null; then
        echo "npm not found: the editor needs Node.js 20 or newer with npm" >&2
        exit 1
    fi
    local stamp="$WEBAPP/node_modules/.installed"
    local digest
    digest="$(sha256sum "$WEBAPP/package-lock.json" | cut -d' ' -f1)"
    if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$digest" ]; then
        echo "==> installing the editor's npm packages"
        (cd "$WEBAPP" && npm ci --no-audit --no-fund --loglevel=error)
        echo "$digest" >"$stamp"
    fi
}

# Builds the editor into webapp/dist (served by FastAPI at /) when its sources changed.
build_webapp() {
    local stamp="$WEBAPP/dist/.built"
    local digest
    digest="$(cd "$WEBAPP" && find index.html package-lock.json tsconfig.json vite.config.ts src \
        -type f -print0 | sort -z | xargs -0 sha256sum | sha256sum | cut -d' ' -f1)"
    if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$digest" ]; then
        echo "==> building the editor (webapp/dist)"
        (cd "$WEBAPP" && npm run --silent build >/dev/null)
        echo "$digest" >"$stamp"
    fi
}
