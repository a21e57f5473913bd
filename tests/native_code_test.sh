#!/usr/bin/env bash
# Fails if one of speclink's inline functions is compiled into an object built with the native
# flags (lib/CMakeLists.txt, SPECLINK_NATIVE_SOURCES) and also into another object: the linker
# keeps one copy of such a weak symbol for the whole program, so code compiled for the build
# machine could run where plain code was compiled, or the other way round (the one-definition
# rule). Third-party templates (std, glm) the native objects instantiate out of line are counted
# and listed, not failed: an optimized build inlines them all (0 below); an unoptimized or
# sanitized one keeps some, compiled both ways like any library template.
# Usage: native_code_test.sh LIBRARY NATIVE_MEMBER... -- OTHER_OBJECT...
set -euo pipefail
lib=$1
shift
natives=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do
  natives+=("$1")
  shift
done
[ $# -gt 0 ] && shift
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# "member symbol" for every weak code symbol (nm type W) the library's members define.
nm -A --defined-only "$lib" | awk '$(NF-1) == "W" { n = split($1, p, ":"); print p[n-1], $NF }' \
  >"$tmp/lib"
members=$(nm -A --defined-only "$lib" | awk '{ n = split($1, p, ":"); print p[n-1] }' | sort -u)
: >"$tmp/native"
for member in "${natives[@]}"; do
  if ! grep -qxF "$member" <<<"$members"; then
    echo "native_code_test: no member $member in $lib" >&2
    exit 1
  fi
  awk -v m="$member" '$1 == m { print $2 }' "$tmp/lib" >>"$tmp/native"
done
awk -v list=" ${natives[*]} " 'index(list, " " $1 " ") == 0 { print $2 }' "$tmp/lib" >"$tmp/plain"
# The other objects, less precompiled headers (.gch: not object files).
others=()
for o in "$@"; do
  [[ $o == *.gch ]] || others+=("$o")
done
if [ ${#others[@]} -gt 0 ]; then
  nm --defined-only "${others[@]}" | awk 'NF >= 2 && $(NF-1) == "W" { print $NF }' >>"$tmp/plain"
fi
sort -u -o "$tmp/native" "$tmp/native"
sort -u -o "$tmp/plain" "$tmp/plain"
comm -12 "$tmp/native" "$tmp/plain" >"$tmp/shared"
# Names in namespace speclink (mangled _ZN8speclink..., _ZNK8speclink... for const members).
grep -E '^_ZNK?8speclink' "$tmp/shared" >"$tmp/ours" || true
grep -vE '^_ZNK?8speclink' "$tmp/shared" >"$tmp/theirs" || true
echo "native_code_test: ${natives[*]} define $(wc -l <"$tmp/native") weak symbols;" \
  "$(wc -l <"$tmp/theirs") third-party ones also in the other objects"
c++filt <"$tmp/theirs" | sed 's/^/  /'
if [ -s "$tmp/ours" ]; then
  echo "speclink's inline functions compiled both with the native flags and without them:"
  c++filt <"$tmp/ours" | sed 's/^/  /'
  exit 1
fi
