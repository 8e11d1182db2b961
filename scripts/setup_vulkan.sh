#!/usr/bin/env bash
# Make SAPIEN 3.0.3 able to render on a machine without a GPU, by giving it Mesa >= 25 lavapipe (a CPU
# Vulkan driver). Debian 12's own Mesa 22 lavapipe lacks descriptorBindingPartiallyBound, which SAPIEN needs.
#
# Usage:  eval "$(scripts/setup_vulkan.sh)"            # set up if needed, export the variables
#         scripts/setup_vulkan.sh --check              # same, then render one picture with ${PYTHON:-python3}
# stdout: only `export ...` lines (none when the machine has a working Vulkan driver of its own); notes: stderr.
#
# - NVIDIA Vulkan driver present: nothing is changed, nothing is exported.
# - Otherwise (Debian only): lavapipe and the libraries it needs that the system lacks (or has too old) are
#   downloaded with apt-get from the mirror the system's apt sources already name, using PRIVATE apt state,
#   and unpacked with `dpkg -x` into ${SCVLA_VULKAN_DIR:-$HOME/.cache/lerobot_scvla/vulkan}. The system
#   (dpkg database, /usr, apt lists) is never touched, so no root is needed and a system's GL stack is not
#   upgraded under other programs; the Vulkan loader (libvulkan1) is taken privately as well for the same reason.
# - A later run finds <dir>/env.sh working and only prints it (no network).
set -euo pipefail

CHECK=0
case "${1:-}" in
  --check) CHECK=1 ;;
  "") ;;
  *) echo "usage: $0 [--check]" >&2; exit 2 ;;
esac
DIR="${SCVLA_VULKAN_DIR:-$HOME/.cache/lerobot_scvla/vulkan}"
MIN_MESA=25

note() { echo "setup_vulkan: $*" >&2; }
die() { note "ERROR: $*"; exit 1; }

# Render a 224x224 picture of a red box on grey; fails unless the box covers part (not all) of it.
check_render() {
  "${PYTHON:-python3}" - <<'EOF'
import time, numpy as np, sapien
t = time.time()
scene = sapien.Scene()
b = scene.create_actor_builder()
b.add_box_visual(half_size=[0.2, 0.2, 0.2], material=[0.8, 0.2, 0.2])
b.build_static(name="box")
scene.set_ambient_light([0.3, 0.3, 0.3])
scene.add_directional_light([0.3, 0.5, -1], [1.0, 1.0, 1.0])
cam = scene.add_camera("cam", 224, 224, 1.0, 0.01, 10.0)
cam.set_local_pose(sapien.Pose([-1.0, 0.0, 0.3]))  # SAPIEN cameras look along +x
scene.update_render(); cam.take_picture()
rgb = np.asarray(cam.get_picture("Color"))[..., :3]
red = float((rgb[..., 0] > rgb[..., 1] + 0.1).mean())  # the box's share of the picture
assert rgb.shape == (224, 224, 3) and rgb.max() > rgb.min() and 0.02 < red < 0.98, f"bad picture ({red=})"
print(f"setup_vulkan: render OK on {sapien.render.get_device_summary().splitlines()[0]}: "
      f"box covers {red:.0%} of 224x224, {time.time() - t:.1f}s", flush=True)
EOF
}

finish() {  # $1: file of export lines (may be empty)
  if [[ -s "$1" ]]; then cat "$1"; fi
  if (( CHECK )); then
    # shellcheck disable=SC1090
    ( if [[ -s "$1" ]]; then . "$1"; fi; check_render ) >&2 || die "SAPIEN could not render"
  fi
  exit 0
}

# 1. A Vulkan driver of the machine's own: NVIDIA's (its ICD file; or nvidia-smi works and libGLX_nvidia.so.0 is
#    there, in which case SAPIEN supplies the ICD file itself), or a system-installed Mesa >= 25.
if compgen -G "/usr/share/vulkan/icd.d/nvidia*.json" >/dev/null || compgen -G "/etc/vulkan/icd.d/nvidia*.json" >/dev/null \
   || { nvidia-smi -L >/dev/null 2>&1 && ldconfig -p 2>/dev/null | grep -q 'libGLX_nvidia\.so\.0'; }; then
  note "NVIDIA Vulkan driver found; nothing to do"; finish /dev/null
fi
sysmesa="$(dpkg-query -W -f='${Status} ${Version}' mesa-vulkan-drivers 2>/dev/null || true)"
if [[ "$sysmesa" == "install ok installed "* ]] && dpkg --compare-versions "${sysmesa##* }" ge "$MIN_MESA~" \
   && dpkg-query -W -f='${Status}' libvulkan1 2>/dev/null | grep -q 'ok installed'; then
  note "system Mesa ${sysmesa##* } Vulkan drivers are recent enough; nothing to do"; finish /dev/null
fi

# 2. Private lavapipe already set up and complete (its ICD's library is there and links): print it.
env_ok() {
  [[ -s "$DIR/env.sh" ]] || return 1
  # shellcheck disable=SC1091
  ( . "$DIR/env.sh"; lib="$(sed -n 's/.*"library_path": *"\([^"]*\)".*/\1/p' "$VK_ICD_FILENAMES")"
    [[ -f "$lib" ]] && ! ldd "$lib" | grep -q 'not found' ) 2>/dev/null
}
if env_ok; then finish "$DIR/env.sh"; fi

# 3. Set it up.
if ! command -v apt-get >/dev/null || ! command -v dpkg >/dev/null; then
  die "no Vulkan driver, and not a Debian machine: install Mesa >= $MIN_MESA lavapipe (mesa-vulkan-drivers) yourself"
fi
mkdir -p "$DIR"
exec 9>"$DIR/.lock"; flock 9   # two runs at once (parallel CI jobs): one sets up, the other waits and reuses
if env_ok; then finish "$DIR/env.sh"; fi

# shellcheck disable=SC1091
codename="$(. /etc/os-release && echo "${VERSION_CODENAME:-}")"
[[ -n "$codename" ]] || die "no VERSION_CODENAME in /etc/os-release"

# The first apt source whose suites include the codename: one-line `deb [opts] URI SUITE COMP...` entries
# (in sources.list and sources.list.d/*.list) and deb822 stanzas (sources.list.d/*.sources).
# Prints "URI SIGNED-BY|-" and the entry's suites, one line.
find_mirror() {
  local f
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
    [[ -f "$f" ]] || continue
    awk -v c="$codename" '{ l = $0; sb = "-"; sub(/#.*/, "", l)
        if (match(l, /\[[^]]*\]/)) {   # [opts]: keep signed-by, drop the rest
          o = substr(l, RSTART, RLENGTH); l = substr(l, 1, RSTART - 1) " " substr(l, RSTART + RLENGTH)
          if (match(o, /signed-by=[^] ]+/)) sb = substr(o, RSTART + 10, RLENGTH - 10) }
        n = split(l, f, " "); if (n >= 3 && f[1] == "deb" && f[3] == c) { print f[2], sb, c; exit } }' "$f"
  done
  for f in /etc/apt/sources.list.d/*.sources; do
    [[ -f "$f" ]] || continue
    awk -v c="$codename" 'function flush() {
        if (t ~ /(^| )deb( |$)/ && en !~ /^(no|false)$/ && (" " s " ") ~ (" " c " ")) { print u, sb, s; found = 1; exit }
        t = u = s = en = ""; sb = "-" }
      BEGIN { sb = "-" }
      /^[ \t]*$/ { flush(); next }
      { v = $0; sub(/^[^:]*:[ \t]*/, "", v); k = tolower($1) }
      k == "types:" { t = v } k == "uris:" { split(v, a, " "); u = a[1] } k == "suites:" { s = v }
      k == "enabled:" { en = tolower(v) } k == "signed-by:" && v != "" { sb = v }
      END { if (!found) flush() }' "$f"
  done
}
read -r uri signed_by suites < <(find_mirror | head -n1) || true
[[ -n "${uri:-}" ]] || die "no apt source names suite '$codename'"
note "using the apt source $uri (suites: $suites)"

APT=(-o "Dir::State::Lists=$DIR/apt/lists" -o "Dir::Etc::SourceList=$DIR/apt/sources.list"
     -o Dir::Etc::SourceParts=/dev/null -o "Dir::Cache=$DIR/apt/cache" -o Debug::NoLocking=true)
if [[ $EUID -eq 0 ]]; then APT+=(-o APT::Sandbox::User=root); fi  # _apt cannot enter a private $HOME
mkdir -p "$DIR/apt/lists/partial" "$DIR/apt/cache/archives/partial"
opt=""; if [[ "$signed_by" != "-" ]]; then opt="[signed-by=$signed_by] "; fi
write_sources() { local s; for s in "$@"; do echo "deb ${opt}$uri $s main"; done > "$DIR/apt/sources.list"; }
apt_update() { apt-get "${APT[@]}" -qq update >&2 || die "apt-get update failed (private lists in $DIR/apt)"; }

# The release's own Mesa first (Debian 13 has 25.x); if too old, the same mirror's <codename>-backports.
read -ra suite_list <<<"$suites"
write_sources "${suite_list[@]}"; apt_update
target=()
candidate() { apt-cache "${APT[@]}" "${target[@]}" policy mesa-vulkan-drivers | sed -n 's/^ *Candidate: *//p'; }
newer() { dpkg --compare-versions "${1:-0}" ge "$MIN_MESA~" 2>/dev/null; }
cand="$(candidate)"
if ! newer "$cand"; then
  note "the release's mesa-vulkan-drivers is ${cand:-missing}; using $codename-backports"
  write_sources "${suite_list[@]}" "$codename-backports"; apt_update
  target=(-t "$codename-backports"); cand="$(candidate)"
  newer "$cand" || die "no mesa-vulkan-drivers >= $MIN_MESA in $codename-backports either (${cand:-none})"
fi
note "mesa-vulkan-drivers $cand"

# What to fetch: packages that a simulated install against the SYSTEM's dpkg status would install or upgrade
# (so what the system has at a good enough version is skipped), kept to mesa-vulkan-drivers' own dependency
# closure (the simulation also upgrades the system's GL packages because of Breaks: those are not needed).
# libc6 is never taken privately (a private libc on LD_LIBRARY_PATH breaks every program).
closure="$(apt-cache "${APT[@]}" "${target[@]}" depends --recurse --no-recommends --no-suggests --no-conflicts \
  --no-breaks --no-replaces --no-enhances mesa-vulkan-drivers | grep -v '^[ <]' | sort -u)"
if sim="$(apt-get "${APT[@]}" "${target[@]}" -s install mesa-vulkan-drivers 2>/dev/null)"; then
  mapfile -t pkgs < <(echo "$sim" | awk 'NR == FNR { want[$1] = 1; next } $1 == "Inst" && want[$2] && $2 != "libc6" {
           v = ($3 ~ /^\[/) ? $4 : $3; sub(/^\(/, "", v); print $2 "=" v }' <(echo "$closure") -)
else
  # The system's own dependencies are broken (apt refuses to plan anything): take each package of the closure
  # that is missing or older than the candidate, but never the C/C++ runtime every Debian has.
  note "apt-get cannot plan an install on this system (broken dependencies?); comparing versions instead"
  mapfile -t pkgs < <(grep -vxE 'libc6|libgcc-s1|libstdc\+\+6|gcc-[0-9]+-base' <<<"$closure" \
    | xargs apt-cache "${APT[@]}" "${target[@]}" policy \
    | awk '/^[^ ]/ { p = $1; sub(/:$/, "", p) } /^  Installed:/ { i = $2 } /^  Candidate:/ { print p, i, $2 }' \
    | while read -r p i c; do
        if [[ "$c" != "(none)" ]] && { [[ "$i" == "(none)" ]] || dpkg --compare-versions "$i" lt "$c"; }; then echo "$p=$c"; fi
      done)
fi
[[ " ${pkgs[*]} " == *" mesa-vulkan-drivers="* ]] || pkgs+=("mesa-vulkan-drivers=$cand")
note "downloading ${pkgs[*]}"

rm -rf "$DIR/env.sh" "$DIR/root" "$DIR/debs"; mkdir -p "$DIR/root" "$DIR/debs"
( cd "$DIR/debs" && apt-get "${APT[@]}" -qq download "${pkgs[@]}" >&2 ) || die "apt-get download failed"
for deb in "$DIR"/debs/*.deb; do dpkg -x "$deb" "$DIR/root"; done
rm -rf "$DIR/debs" "$DIR/root/usr/share/doc" "$DIR/root/usr/share/lintian"

lvp="$(find "$DIR/root" -name libvulkan_lvp.so -print -quit)"
[[ -n "$lvp" ]] || die "libvulkan_lvp.so not found in the unpacked packages"
libdir="$(dirname "$lvp")"; ldpath="$libdir"   # usr/lib/<triplet>, and lib/<triplet> (bookworm's liblzma5...)
if [[ -d "$DIR/root/lib/${libdir##*/}" ]]; then ldpath+=":$DIR/root/lib/${libdir##*/}"; fi
find "$libdir" -maxdepth 1 -name 'libvulkan_*.so' ! -name libvulkan_lvp.so -delete  # other GPUs' drivers
missing="$(LD_LIBRARY_PATH="$ldpath" ldd "$lvp" 2>&1 | grep 'not found' | sed 's/^[[:space:]]*//; s/ (required by .*//' | sort -u | head -n5 | tr '\n' ';')" || true
[[ -z "$missing" ]] || die "libvulkan_lvp.so still misses: $missing"

# Our ICD json: the packaged one, with an absolute library_path.
src_icd="$(find "$DIR/root" -name 'lvp_icd*.json' -print -quit)"
api="$(sed -n 's/.*"api_version": *"\([^"]*\)".*/\1/p' "$src_icd" 2>/dev/null | head -n1)"
cat > "$DIR/lvp_icd.json" <<EOF
{
    "ICD": {
        "api_version": "${api:-1.3.0}",
        "library_path": "$lvp"
    },
    "file_format_version": "1.0.0"
}
EOF
cat > "$DIR/env.sh.tmp" <<EOF
export VK_ICD_FILENAMES="$DIR/lvp_icd.json"
export VK_DRIVER_FILES="$DIR/lvp_icd.json"
export LD_LIBRARY_PATH="$ldpath\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
EOF
mv "$DIR/env.sh.tmp" "$DIR/env.sh"
rm -rf "$DIR/apt"  # the private apt lists (~20 MB) are only needed to set up
note "lavapipe (Mesa $cand) set up in $DIR ($(du -sh "$DIR" | cut -f1))"
finish "$DIR/env.sh"
