#!/usr/bin/env bash
# Install Mesa's software Vulkan driver (lavapipe) when no Vulkan driver is present.
# GGUI's offscreen renderer needs a Vulkan loader and at least one ICD.
set -euo pipefail
have_loader() { ldconfig -p 2>/dev/null | grep -q 'libvulkan\.so\.1'; }
have_icd() { ls /usr/share/vulkan/icd.d/*.json /etc/vulkan/icd.d/*.json >/dev/null 2>&1; }
if have_loader && have_icd; then
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "snake-taichi: no Vulkan driver found; run 'sudo apt-get install mesa-vulkan-drivers libvulkan1' (or pass --no-render)" >&2
  exit 0
fi
echo "snake-taichi: installing Mesa's software Vulkan driver (mesa-vulkan-drivers libvulkan1)"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends mesa-vulkan-drivers libvulkan1 >/dev/null
