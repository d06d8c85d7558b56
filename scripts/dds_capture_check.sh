#!/usr/bin/env bash
# Run the integration suite while capturing on every non-loopback interface, and count the
# DDS/RTPS packets seen there (expected: 0, the suite's DDS is confined to shared memory).
#   sudo bash scripts/dds_capture_check.sh [pytest args, default: test/integration]
# Needs tcpdump (apt-get install tcpdump) and root. Prints "RTPS packets off loopback: N".
set -eo pipefail
cd "$(dirname "$0")/.."
command -v tcpdump >/dev/null || { echo "tcpdump is not installed (apt-get install tcpdump)"; exit 2; }
ifaces=$(ls /sys/class/net | grep -v '^lo$' || true)
[ -n "$ifaces" ] || { echo "no non-loopback interface"; exit 0; }
dir=$(mktemp -d)
pids=()
for i in $ifaces; do
  # RTPS: UDP datagrams whose payload starts with "RTPS" (0x52545053); also any UDP to the DDS
  # default port range 7400-7700, to count discovery attempts even if malformed.
  tcpdump -i "$i" -n -U -w "$dir/$i.pcap" 'udp and (udp[8:4] = 0x52545053 or portrange 7400-7700)' \
      >/dev/null 2>&1 &
  pids+=($!)
done
sleep 1
rc=0
make build >/dev/null
( source scripts/ros_env.sh && python -m pytest "${@:-test/integration}" -q ) || rc=$?
sleep 1
kill -INT "${pids[@]}" 2>/dev/null || true
wait "${pids[@]}" 2>/dev/null || true
total=0
for i in $ifaces; do
  n=$( [ -s "$dir/$i.pcap" ] && tcpdump -r "$dir/$i.pcap" -n 2>/dev/null | wc -l || echo 0)
  echo "interface $i: $n packets"
  total=$((total + n))
done
echo "RTPS packets off loopback: $total (tests exit code $rc)"
rm -rf "$dir"
[ "$total" -eq 0 ] && [ "$rc" -eq 0 ]
