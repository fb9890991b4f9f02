#!/usr/bin/env bash
# stage-binaries.sh BIN_DIR OUT_DIR TARGET...   (runs inside the builder image)
#
# For each target: copies BIN_DIR/TARGET to OUT_DIR/bin/ without debug sections, and writes
# OUT_DIR/TARGET.packages, the Debian packages that own the shared libraries the binary loads
# (ldd -> dpkg -S), one per line. ambulo-health-probe is every server image's HEALTHCHECK, so
# its libraries are added to each list. The runtime images install exactly these packages.
set -euo pipefail
bin_dir=$1 out_dir=$2
shift 2
mkdir -p "$out_dir/bin"

owner_of() {  # the package owning a library path; usrmerge means dpkg may know either spelling
  local path=$1 real candidate
  real=$(readlink -f "$path")
  for candidate in "$path" "$real" "/usr$path" "/usr$real" "${path#/usr}" "${real#/usr}"; do
    if dpkg-query -S "$candidate" >/dev/null 2>&1; then
      dpkg-query -S "$candidate" | head -n1 | cut -d: -f1
      return 0
    fi
  done
  echo "stage-binaries: no package owns $path" >&2
  return 1
}

libraries_of() {
  local missing
  missing=$(ldd "$1" | grep 'not found' || true)
  if [ -n "$missing" ]; then
    echo "stage-binaries: $1 has unresolved libraries: $missing" >&2
    return 1
  fi
  ldd "$1" | awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// { print $1 }'
}

for target in "$@"; do
  objcopy --strip-debug "$bin_dir/$target" "$out_dir/bin/$target"
  {
    for lib in $(libraries_of "$bin_dir/$target"); do owner_of "$lib"; done
    if [ "$target" != ambulo ] && [ -x "$bin_dir/ambulo-health-probe" ]; then
      for lib in $(libraries_of "$bin_dir/ambulo-health-probe"); do owner_of "$lib"; done
    fi
  } | sort -u > "$out_dir/$target.packages"
  echo "stage-binaries: $target: $(wc -l < "$out_dir/$target.packages") packages," \
       "$(du -h "$out_dir/bin/$target" | cut -f1)" >&2
done
