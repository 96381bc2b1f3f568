#!/usr/bin/env bash
# Set botlab up on an MBot's Raspberry Pi: virtual environment, udev rule, boot service.
# Run from the checkout: bash scripts/install_mbot.sh [--bridge-only]
set -euo pipefail
cd "$(dirname "$0")/.."
make install
sudo cp scripts/99-mbot-lcm.rules scripts/99-rplidar.rules /etc/udev/rules.d/
sudo usermod -aG dialout "$USER"  # the board and lidar devices are for the dialout group, not the world
sudo udevadm control --reload && sudo udevadm trigger
unit=botlab.service
[ "${1:-}" = "--bridge-only" ] && unit=botlab-bridge.service
sed -e "s#/home/mbot/botlab#$PWD#g" -e "s#User=mbot#User=$USER#" "scripts/$unit" | sudo tee "/etc/systemd/system/$unit" >/dev/null
sudo systemctl daemon-reload
sudo systemctl enable --now "$unit"
echo "installed $unit; follow it with: journalctl -fu ${unit%.service}"
