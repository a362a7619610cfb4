#!/usr/bin/env bash
# Downloads the EuRoC MAV dataset (Burri et al., IJRR 2016) as its 11 ASL zips and unpacks
# each to DIR/<sequence>/mav0, ready for `dvio bench --dataset DIR/*`.
#
#   scripts/download_euroc.sh [--sequences "MH_01_easy V1_01_easy ..."] [--mirror URL]
#                             [--checksums FILE] [--keep-zips] DIR
#
# * Resumable: a zip is fetched to DIR/.downloads/<seq>.zip.part with `curl -C -` (an
#   interrupted download continues where it stopped) and renamed when complete; a sequence
#   already unpacked (DIR/<seq>/mav0/cam0/data.csv present) is skipped, so re-running the
#   script after an interruption only does what is left.
# * Checksum-verified: against FILE (--checksums, `sha256sum` format: "<sha256>  <seq>.zip")
#   or the mirror's own SHA256SUMS when it has one. The ETH server publishes no checksums,
#   so without either the script checks every member's CRC-32 stored in the zip
#   (`unzip -tq`) and records the zip's SHA-256 in DIR/SHA256SUMS; a later run (or another
#   machine given --checksums DIR/SHA256SUMS) verifies against it. A zip that fails its
#   check is deleted and the script stops with an error naming it.
# * Unpacked atomically: into DIR/<seq>.partial, renamed to DIR/<seq> once complete.
# * --mirror: the dataset root (default: the ETH Zurich ASL server); file:// URLs work, with
#   the same layout: <mirror>/{machine_hall,vicon_room1,vicon_room2}/<seq>/<seq>.zip.
#   The tests use a file:// mirror holding a small zipped rendered sequence.
# Needs curl, unzip and sha256sum (scripts/install_deps.sh installs them). About 12 GB for
# all 11 sequences.
set -euo pipefail

ALL_SEQUENCES="MH_01_easy MH_02_easy MH_03_medium MH_04_difficult MH_05_difficult V1_01_easy V1_02_medium \
V1_03_difficult V2_01_easy V2_02_medium V2_03_difficult"
MIRROR="http://robotics.ethz.ch/~asl-datasets/ijrr_euroc_mav_dataset"
sequences="$ALL_SEQUENCES"
checksums=""
keep_zips=0
dir=""

usage() {
  sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'
  exit "${1:-0}"
}

while [ $# -gt 0 ]; do
  case "$1" in
    --sequences) sequences="${2:?--sequences needs a list}"; shift 2 ;;
    --sequences=*) sequences="${1#*=}"; shift ;;
    --mirror) MIRROR="${2:?--mirror needs a URL}"; shift 2 ;;
    --mirror=*) MIRROR="${1#*=}"; shift ;;
    --checksums) checksums="${2:?--checksums needs a file}"; shift 2 ;;
    --checksums=*) checksums="${1#*=}"; shift ;;
    --keep-zips) keep_zips=1; shift ;;
    -h|--help) usage 0 ;;
    -*) echo "download_euroc: unknown option $1" >&2; usage 2 ;;
    *) [ -z "$dir" ] || { echo "download_euroc: one DIR only ($dir, $1)" >&2; exit 2; }; dir="$1"; shift ;;
  esac
done
[ -n "$dir" ] || { echo "download_euroc: DIR missing" >&2; usage 2; }
for tool in curl unzip sha256sum; do
  command -v "$tool" > /dev/null || { echo "download_euroc: $tool not found (scripts/install_deps.sh)" >&2; exit 1; }
done
[ -z "$checksums" ] || [ -f "$checksums" ] || { echo "download_euroc: --checksums $checksums: no such file" >&2; exit 1; }
MIRROR="${MIRROR%/}"

folder_of() {
  case "$1" in
    MH_*) echo machine_hall ;;
    V1_*) echo vicon_room1 ;;
    V2_*) echo vicon_room2 ;;
    *) return 1 ;;
  esac
}

mkdir -p "$dir/.downloads"
dir="$(cd "$dir" && pwd)"
downloads="$dir/.downloads"

# The mirror's SHA256SUMS (optional): lines "<sha256>  <seq>.zip" or with the mirror path.
mirror_sums="$downloads/mirror.SHA256SUMS"
if [ -z "$checksums" ]; then
  if curl -fsSL -o "$mirror_sums.part" "$MIRROR/SHA256SUMS" 2> /dev/null; then
    mv "$mirror_sums.part" "$mirror_sums"
    checksums="$mirror_sums"
    echo "download_euroc: verifying against $MIRROR/SHA256SUMS"
  else
    rm -f "$mirror_sums.part"
  fi
fi

expected_sum() {  # $1 = zip name; prints the expected sha256 or nothing
  local file
  for file in "$checksums" "$dir/SHA256SUMS"; do
    [ -n "$file" ] && [ -f "$file" ] || continue
    awk -v name="$1" '{ n = $2; sub(/^\*/, "", n); k = split(n, p, "/"); if (p[k] == name) { print $1; exit } }' "$file"
  done | head -n 1
}

status=0
for seq in $sequences; do
  folder="$(folder_of "$seq")" || { echo "download_euroc: unknown sequence '$seq' (one of: $ALL_SEQUENCES)" >&2; exit 2; }
  if [ -f "$dir/$seq/mav0/cam0/data.csv" ]; then
    echo "download_euroc: $seq: already unpacked in $dir/$seq, skipped"
    continue
  fi
  zip="$downloads/$seq.zip"
  url="$MIRROR/$folder/$seq/$seq.zip"
  if [ ! -f "$zip" ]; then
    echo "download_euroc: $seq: fetching $url"
    # -C -: continue a partial download; --retry for flaky links. A complete .part is
    # renamed only after curl reports success.
    if ! curl -fL --retry 3 -C - -o "$zip.part" "$url"; then
      echo "download_euroc: $seq: download failed ($url); run again to resume" >&2
      status=1
      continue
    fi
    mv "$zip.part" "$zip"
  fi
  actual="$(sha256sum "$zip" | awk '{print $1}')"
  expected="$(expected_sum "$seq.zip")"
  if [ -n "$expected" ]; then
    if [ "$actual" != "$expected" ]; then
      echo "download_euroc: $seq: SHA-256 mismatch for $zip (expected $expected, got $actual); deleted, run again" >&2
      rm -f "$zip"
      status=1
      continue
    fi
    echo "download_euroc: $seq: SHA-256 ok"
  else
    if ! unzip -tq "$zip" > /dev/null; then
      echo "download_euroc: $seq: $zip is corrupt (zip CRC check failed); deleted, run again" >&2
      rm -f "$zip"
      status=1
      continue
    fi
    echo "$actual  $seq.zip" >> "$dir/SHA256SUMS"
    echo "download_euroc: $seq: zip CRCs ok (no published checksum; SHA-256 recorded in $dir/SHA256SUMS)"
  fi
  rm -rf "$dir/$seq.partial"
  mkdir -p "$dir/$seq.partial"
  unzip -q "$zip" -d "$dir/$seq.partial"
  # EuRoC zips hold mav0/ at the top; accept <seq>/mav0/ too.
  if [ ! -d "$dir/$seq.partial/mav0" ] && [ -d "$dir/$seq.partial/$seq/mav0" ]; then
    mv "$dir/$seq.partial/$seq/mav0" "$dir/$seq.partial/mav0"
    rmdir "$dir/$seq.partial/$seq" 2> /dev/null || true
  fi
  if [ ! -f "$dir/$seq.partial/mav0/cam0/data.csv" ]; then
    echo "download_euroc: $seq: $zip has no mav0/cam0/data.csv" >&2
    rm -rf "$dir/$seq.partial"
    status=1
    continue
  fi
  rm -rf "$dir/$seq"
  mv "$dir/$seq.partial" "$dir/$seq"
  [ "$keep_zips" -eq 1 ] || rm -f "$zip"
  echo "download_euroc: $seq: unpacked to $dir/$seq/mav0"
done
rmdir "$downloads" 2> /dev/null || true
exit "$status"
