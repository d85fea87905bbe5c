# Sourced by the peer scripts: a throwaway Python venv with one package.
#
#   venv="$(peer_venv "${X_VENV:-/tmp/x-venv}" module pip-package)"
#
# Makes the venv if it is missing and installs the package if the module
# does not import; prints the venv's path.
peer_venv() {
  local venv="$1" module="$2" package="$3"
  [ -x "$venv/bin/python" ] || python3 -m venv "$venv" >&2
  "$venv/bin/python" -c "import $module" 2>/dev/null || "$venv/bin/pip" install -q "$package" >&2
  echo "$venv"
}
