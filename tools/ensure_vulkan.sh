#!/usr/bin/env bash
# Install Mesa's software Vulkan driver (lavapipe) when no Vulkan driver is present,
# and Xvfb (a virtual display for the --show window's test) when it is missing.
set -euo pipefail
# (no grep -q: it closes the pipe early, and pipefail would count ldconfig's SIGPIPE)
have_loader() { ldconfig -p 2>/dev/null | grep 'libvulkan\.so\.1' >/dev/null; }
have_icd() {
  local f
  for f in /usr/share/vulkan/icd.d/*.json /etc/vulkan/icd.d/*.json; do
    [ -e "$f" ] && return 0
  done
  return 1
}
need=()
if ! (have_loader && have_icd); then need+=(mesa-vulkan-drivers libvulkan1); fi
if ! command -v xvfb-run >/dev/null 2>&1; then need+=(xvfb xauth); fi
[ ${#need[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -ne 0 ]; then
  echo "snake-taichi: missing ${need[*]}; run 'sudo apt-get install ${need[*]}' (rendering needs a Vulkan driver, or pass --no-render)" >&2
  exit 0
fi
echo "snake-taichi: installing ${need[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
