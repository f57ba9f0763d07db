#!/usr/bin/env bash
# Checks the layering of docs/architecture.md: every library includes only itself and the libraries
# below it. The libraries and their DEPS come from the CMakeLists.txt of hcp/ and envs/
# (hcp_add_module(NAME ... DEPS ...), add_library(hcp_NAME ...), target_link_libraries(hcp_NAME
# ...); every hcp::X in them counts, in set()/list(APPEND) variables and generator expressions too,
# whatever if() they stand in). A file of hcp/NAME/ (envs/ for hcp::envs) may include
# "hcp/B/..." or "envs/..." only where B is NAME or in NAME's transitive DEPS. hcp::ops owns the
# files its add_library lists (and their headers) and may include only those and the header-only
# headers of their folder, which are checked as its files. apps/ and examples/<name>/ may include
# what their CMakeLists.txt links. A cycle in the DEPS fails too.
#   scripts/check_layers.sh              # the repository (CI and ctest's `layering`)
#   scripts/check_layers.sh --root DIR   # a tree of that shape (test/scripts/test_check_layers.sh)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
while [ $# -gt 0 ]; do
  case "$1" in
    --root) root="$(cd "${2:?--root needs a folder}" && pwd)"; shift 2 ;;
    -h | --help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "check_layers: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
cd "$root"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

dirs=()
for d in hcp envs apps examples; do
  if [ -d "$d" ]; then dirs+=("$d"); fi
done
if [ ! -f hcp/CMakeLists.txt ]; then
  echo "check_layers: no hcp/CMakeLists.txt under $root" >&2
  exit 2
fi

# C<TAB>file<TAB>command<TAB>arguments: each CMake command on one line, comments removed.
find "${dirs[@]}" -name CMakeLists.txt | LC_ALL=C sort >"$tmp/cmake_files"
# shellcheck disable=SC2046  # the file names have no spaces
awk '
  function parse(file, buf,    i, j, k, n, c, depth, inq, cmd, args) {
    n = length(buf); i = 1
    while (i <= n) {
      c = substr(buf, i, 1)
      if (c !~ /[A-Za-z_]/) { i++; continue }
      j = i
      while (j <= n && substr(buf, j, 1) ~ /[A-Za-z0-9_]/) j++
      cmd = substr(buf, i, j - i)
      while (j <= n && substr(buf, j, 1) == " ") j++
      if (substr(buf, j, 1) != "(") { i = j; continue }
      depth = 1; inq = 0; k = j + 1
      while (k <= n && depth > 0) {
        c = substr(buf, k, 1)
        if (inq) { if (c == "\\") k++; else if (c == "\"") inq = 0 }
        else if (c == "\"") inq = 1
        else if (c == "(") depth++
        else if (c == ")") depth--
        k++
      }
      args = substr(buf, j + 1, k - j - 2)
      gsub(/[ \t]+/, " ", args); sub(/^ /, "", args); sub(/ $/, "", args)
      print "C\t" file "\t" tolower(cmd) "\t" args
      i = k
    }
  }
  FNR == 1 && NR > 1 { parse(prev, buf); buf = ""; inq = 0 }
  {
    prev = FILENAME; line = $0; out = ""
    for (i = 1; i <= length(line); i++) {
      c = substr(line, i, 1)
      if (inq) {
        if (c == "\\") { out = out c; i++; c = substr(line, i, 1) } else if (c == "\"") inq = 0
      }
      else if (c == "\"") inq = 1
      else if (c == "#") break
      out = out c
    }
    gsub(/\t/, " ", out)
    buf = buf " " out
  }
  END { if (NR > 0) parse(prev, buf) }
' $(cat "$tmp/cmake_files") </dev/null >"$tmp/records"

# F<TAB>path: the C++ files; I<TAB>path<TAB>line<TAB>included path: their includes of hcp/, envs/.
find "${dirs[@]}" -type f \( -name '*.h' -o -name '*.hpp' -o -name '*.cuh' -o -name '*.cpp' \
  -o -name '*.cc' -o -name '*.cu' \) | LC_ALL=C sort >"$tmp/sources"
sed 's/^/F\t/' "$tmp/sources" >>"$tmp/records"
if [ -s "$tmp/sources" ]; then
  include_re='^([^:]*):([0-9]+):[[:space:]]*#[[:space:]]*include[[:space:]]*["<]([^">]*)[">].*'
  # shellcheck disable=SC2046
  { grep -HnE '^[[:space:]]*#[[:space:]]*include[[:space:]]*["<](hcp|envs)/' \
      $(cat "$tmp/sources") || true; } |
    sed -E "s/$include_re/I\t\1\t\2\t\3/" >>"$tmp/records"
fi

awk -F '\t' '
  function dirname(p) { if (p !~ /\//) return "."; sub(/\/[^\/]*$/, "", p); return p }
  function basename(p) { sub(/.*\//, "", p); return p }
  function stem(p) { sub(/\.[^.\/]*$/, "", p); return p }
  # The library names of every hcp::X in text, ${VAR}s expanded (every set() and list() of VAR).
  function refs(text, lvl,    out, t, v) {
    out = ""; t = text
    while (match(t, /hcp::[A-Za-z0-9_]+/)) {
      out = out " " substr(t, RSTART + 5, RLENGTH - 5); t = substr(t, RSTART + RLENGTH)
    }
    t = text
    while (lvl < 10 && match(t, /\$\{[A-Za-z0-9_]+\}/)) {
      v = substr(t, RSTART + 2, RLENGTH - 3); t = substr(t, RSTART + RLENGTH)
      if (v in val) out = out refs(val[v], lvl + 1)
    }
    return out
  }
  function add_deps(name, list,    n, a, k) {
    n = split(list, a, " ")
    for (k = 1; k <= n; k++)
      if (index(" " deps[name] " ", " " a[k] " ") == 0) deps[name] = deps[name] " " a[k]
  }
  function add_member(name, path,    s, e, ext) {
    member[path] = name
    s = stem(path)
    split("h hpp cuh", ext, " ")
    for (e = 1; e <= 3; e++) if ((s "." ext[e]) in isfile) member[s "." ext[e]] = name
    libdir[name] = dirname(path)
  }
  function header_only(p,    s) {
    if (p !~ /\.(h|hpp|cuh)$/) return 0
    s = stem(p)
    return !((s ".cpp") in isfile || (s ".cc") in isfile || (s ".cu") in isfile)
  }
  # The library that owns path p: a file library that lists it, else the longest module folder.
  function owner(p,    l, best, bl) {
    if (p in member) return member[p]
    best = ""; bl = 0
    for (l in folder)
      if (index(p, folder[l] "/") == 1 && length(folder[l]) > bl) {
        best = l; bl = length(folder[l])
      }
    return best
  }
  function guess(p,    a) {
    if (p ~ /^envs\//) return "envs"
    split(p, a, "/"); return a[2]
  }
  function dfs(u,    n, a, k, v, s, path) {
    color[u] = 1; stack[++sp] = u
    n = split(deps[u], a, " ")
    for (k = 1; k <= n; k++) {
      v = a[k]
      if (!(v in lib)) continue
      if (color[v] == 1) {
        path = ""
        for (s = 1; s <= sp; s++) if (stack[s] == v) break
        for (; s <= sp; s++) path = path "hcp::" stack[s] " -> "
        print "check_layers: a cycle in the declared DEPS: " path "hcp::" v " (" libfile[u] ")"
        bad++
      } else if (color[v] == 0) dfs(v)
    }
    sp--; color[u] = 2
  }
  # One include (index i) from a file of library a (kind: "lib" or "unit"); returns 1 when allowed.
  function check(i, a, kind, src,    b, t, msg) {
    t = it[i]; b = owner(t); if (b == "") b = guess(t)
    if (kind == "unit") {
      if (reach_unit[a, b]) return 1
      print src ":" il[i] ": " a " includes " t ", but " a "/CMakeLists.txt does not link hcp::" b
      return 0
    }
    if (b == a || reach[a, b]) return 1
    if (kind_of[a] == "files" && dirname(t) == libdir[a] && header_only(t)) {
      if (!(t in queued_for_files)) { queued_for_files[t] = a; queue[++nq] = t }
      return 1
    }
    msg = (kind_of[a] == "files") ? "hcp::" a : folder[a]
    print src ":" il[i] ": " msg " includes " t ", but hcp::" a " does not depend on hcp::" b \
          " (" libfile[a] ")"
    return 0
  }
  $1 == "C" { nc++; cf[nc] = $2; cc[nc] = $3; ca[nc] = $4 }
  $1 == "F" { isfile[$2] = 1 }
  $1 == "I" { ni++; ip[ni] = $2; il[ni] = $3; it[ni] = $4; incs[$2] = incs[$2] " " ni }
  END {
    for (c = 1; c <= nc; c++) {
      n = split(ca[c], a, " ")
      if (cc[c] == "set" && n >= 1) {
        t = ca[c]; sub(/^[^ ]* ?/, "", t); val[a[1]] = val[a[1]] " " t
      }
      if (cc[c] == "list" && n >= 2 && a[1] ~ /^(APPEND|PREPEND|INSERT)$/) {
        v = a[2]; t = ca[c]; sub(/^[^ ]* [^ ]* ?/, "", t); val[v] = val[v] " " t
      }
    }
    for (c = 1; c <= nc; c++) {
      if (cf[c] !~ /^(hcp|envs)\//) continue
      n = split(ca[c], a, " "); d = dirname(cf[c])
      if (cc[c] == "hcp_add_module" && n >= 1) {
        name = a[1]; if (!(name in lib)) order[++nlib] = name
        lib[name] = 1; libfile[name] = cf[c]; kind_of[name] = "module"
        folder[name] = (basename(d) == name) ? d : d "/" name
        sect = ""; list = ""
        for (k = 2; k <= n; k++) {
          if (a[k] ~ /^(SOURCES|TORCH_SOURCES|DEPS|PRIVATE_DEPS)$/) { sect = a[k]; continue }
          if (sect == "DEPS" || sect == "PRIVATE_DEPS") list = list " " a[k]
        }
        add_deps(name, refs(list, 0))
      }
    }
    for (c = 1; c <= nc; c++) {
      if (cf[c] !~ /^(hcp|envs)\//) continue
      n = split(ca[c], a, " "); d = dirname(cf[c])
      if (n < 1 || a[1] !~ /^hcp_[A-Za-z0-9_]+$/) continue
      name = substr(a[1], 5)
      if (cc[c] == "add_library" && a[2] != "ALIAS" && !(name in lib)) {
        order[++nlib] = name; lib[name] = 1; libfile[name] = cf[c]; kind_of[name] = "files"
        for (k = 2; k <= n; k++)
          if (a[k] !~ /^(STATIC|SHARED|MODULE|OBJECT|INTERFACE|EXCLUDE_FROM_ALL)$/ &&
              a[k] !~ /[$<>]/)
            add_member(name, d "/" a[k])
      }
    }
    for (c = 1; c <= nc; c++) {
      if (cf[c] !~ /^(hcp|envs)\//) continue
      n = split(ca[c], a, " "); d = dirname(cf[c])
      if (n < 1 || a[1] !~ /^hcp_[A-Za-z0-9_]+$/) continue
      name = substr(a[1], 5)
      if (!(name in lib)) continue
      if (cc[c] == "target_link_libraries") add_deps(name, refs(ca[c], 0))
      if (cc[c] == "target_sources" && kind_of[name] == "files")
        for (k = 2; k <= n; k++)
          if (a[k] !~ /^(PUBLIC|PRIVATE|INTERFACE)$/ && a[k] !~ /[$<>]/)
            add_member(name, d "/" a[k])
    }
    for (o = 1; o <= nlib; o++) {
      l = order[o]
      n = split(deps[l], a, " ")
      for (k = 1; k <= n; k++)
        if (!(a[k] in lib)) {
          print libfile[l] ": hcp::" l " depends on hcp::" a[k] \
                ", which no CMakeLists.txt of hcp/ or envs/ declares"
          bad++
        }
    }
    for (o = 1; o <= nlib; o++) if (color[order[o]] == 0) dfs(order[o])
    # The transitive closure of the DEPS.
    for (l in lib) {
      delete seen; nw = 0
      n = split(deps[l], a, " ")
      for (k = 1; k <= n; k++) work[++nw] = a[k]
      while (nw > 0) {
        u = work[nw--]
        if ((u in seen) || !(u in lib)) continue
        seen[u] = 1; reach[l, u] = 1
        m = split(deps[u], b, " ")
        for (k = 1; k <= m; k++) if (!(b[k] in seen)) work[++nw] = b[k]
      }
    }
    # apps/ and examples/<name>/: what their CMakeLists.txt links, and its closure.
    for (c = 1; c <= nc; c++) {
      if (cf[c] !~ /^(apps|examples)\//) continue
      u = dirname(cf[c]); unit[u] = 1; t = ca[c]
      while (match(t, /hcp(::|_)[A-Za-z0-9_]+/)) {
        l = substr(t, RSTART, RLENGTH); t = substr(t, RSTART + RLENGTH)
        sub(/^hcp(::|_)/, "", l)
        if (!(l in lib)) continue
        reach_unit[u, l] = 1
        for (m in lib) if (reach[l, m]) reach_unit[u, m] = 1
      }
    }
    for (i = 1; i <= ni; i++) {
      s = ip[i]
      if (s ~ /^(apps|examples)\//) {
        u = dirname(s); best = ""
        while (u != "." && u != "") { if (u in unit) { best = u; break }; u = dirname(u) }
        if (best == "") continue  # no CMakeLists.txt: nothing declared to check against
        if (!check(i, best, "unit", s)) bad++
        continue
      }
      l = owner(s)
      if (l == "") {
        f = (s ~ /^hcp\/[^\/]+\//) ? "hcp/" guess(s) : dirname(s)
        print s ":" il[i] ": " f " includes " it[i] ", but " f \
              " is a folder that no hcp_add_module of hcp/CMakeLists.txt declares"
        bad++
        continue
      }
      if (!check(i, l, "lib", s)) bad++
    }
    # The header-only headers that a file library includes are compiled into it: check them as
    # its own files.
    for (q = 1; q <= nq; q++) {
      h = queue[q]; l = queued_for_files[h]
      n = split(incs[h], a, " ")
      for (k = 1; k <= n; k++) if (!check(a[k], l, "lib", h)) bad++
    }
    if (bad > 0) {
      print "check_layers: " bad " offence(s) above: a library includes only itself and the" \
            " libraries below it, with no cycle (docs/architecture.md, ## Layers)" > "/dev/stderr"
      exit 1
    }
    print "check_layers: " nlib " libraries, " ni " includes, no upward or cyclic include"
  }
' "$tmp/records"
