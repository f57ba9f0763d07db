#!/usr/bin/env bash
# Lists the C++ functions longer than MAX lines (default 80), longest first, one a line:
# `<lines> <path>:<first line> <name>`, and fails when there is one. A function's lines run from
# the first line of its signature (its template <...> line, if any) to its closing brace,
# inclusive. Functions are found by brace matching: string, char and raw string literals,
# comments and preprocessor lines are skipped; a `{` at namespace or class level after `)`
# (const, noexcept, override, `-> type` or a constructor's initializer list may follow) opens one.
# Lambdas and local classes count toward the function they are in; namespaces, classes, enums and
# brace initializers are no functions, but member functions defined in a class body are.
#   scripts/function_lengths.sh                  # hcp/, envs/ and apps/, at most 80 lines each
#   scripts/function_lengths.sh --max 120 hcp/eval  # other limits and paths (files or folders)
set -euo pipefail
max=80
if [ "${1:-}" = --max ]; then
  max="${2:?--max needs a number}"
  shift 2
fi
case "$max" in
  '' | *[!0-9]*) echo "function_lengths: --max needs a number, not '$max'" >&2; exit 2 ;;
esac
if [ $# -eq 0 ]; then
  cd "$(dirname "$0")/.."
  set -- hcp envs apps
fi
files=()
while IFS= read -r f; do files+=("$f"); done < <(
  find "$@" -type f \( -name '*.h' -o -name '*.hpp' -o -name '*.cuh' -o -name '*.cpp' \
    -o -name '*.cc' -o -name '*.cu' \) | LC_ALL=C sort)
if [ ${#files[@]} -eq 0 ]; then
  echo "function_lengths: no C++ file in $*" >&2
  exit 2
fi

# One line per function: <lines> <path>:<first line> <name>.
list="$(awk '
  function reset_head() { head = ""; head_line = 0 }
  function add_head(s) {
    if (s == " ") { if (head != "" && head !~ / $/) head = head " "; return }
    if (head == "") head_line = FNR
    head = head s
  }
  # The text after the parenthesized group that h starts with.
  function after_parens(h,    i, n, depth, c) {
    n = length(h); depth = 0
    for (i = 1; i <= n; i++) {
      c = substr(h, i, 1)
      if (c == "(") depth++
      else if (c == ")" && --depth == 0) break
    }
    return substr(h, i + 1)
  }
  # Drops a leading template <...>, [[attribute]], __attribute__((...)) from a signature.
  function bare(h,    i, n, depth, c) {
    while (1) {
      sub(/^ +/, "", h)
      if (h ~ /^\[\[/) { sub(/^\[\[[^\]]*\]\] */, "", h); continue }
      if (h ~ /^(__attribute__|alignas) ?\(/) {
        h = after_parens(substr(h, index(h, "("))); continue
      }
      if (h !~ /^template ?</) break
      n = length(h); depth = 0
      for (i = index(h, "<"); i <= n; i++) {
        c = substr(h, i, 1)
        if (c == "<") depth++
        else if (c == ">" && --depth == 0) break
      }
      h = substr(h, i + 1)
    }
    return h
  }
  function count(s, ch,    t) { t = s; return gsub(ch, "", t) }
  # What a `{` after the signature text h opens: func, ns, class, keep (a brace inside the
  # signature: a default argument, an initializer list member) or other.
  function classify(h) {
    trailers = "((const|noexcept|override|final|volatile|mutable|&|&&|noexcept\\([^()]*\\)) ?)*"
    if (count(h, "\\(") > count(h, "\\)")) return "keep"
    h = bare(h)
    sub(/ +$/, "", h)
    if (h ~ /^(inline )?namespace( |$)/ || h ~ /^extern ""$/) return "ns"
    if (h ~ ("\\) ?" trailers ": ?[^:]"))  # an initializer list
      return (h ~ /[)}]$/) ? "func" : "keep"
    if (h ~ ("\\) ?" trailers "(-> ?[^{};]*)?$"))
      return "func"
    if (h ~ /^((typedef|static|inline|constexpr|const|extern) )*(class|struct|union|enum)( |$)/)
      return "class"
    return "other"
  }
  # The name of the function whose signature is h: the qualified name before its parameters.
  function name_of(h,    p, pre, i, c, depth, op, tail) {
    h = bare(h); tail = ""
    if (match(h, /(^|[^A-Za-z0-9_])operator([^A-Za-z0-9_]|$)/)) {
      op = (substr(h, RSTART, 1) == "o") ? RSTART : RSTART + 1
      p = op + 8
      if (substr(h, p, 2) == "()" || substr(h, p, 3) == " ()") p = index(substr(h, p), ")") + p
      while (p <= length(h) && substr(h, p, 1) != "(") p++
      tail = substr(h, op, p - op); sub(/ +$/, "", tail)
      pre = substr(h, 1, op - 1)
      if (pre !~ /:: *$/) pre = ""  # only a class qualifies it, not its return type
    } else {
      p = index(h, "(")
      if (p == 0) return substr(h, 1, 60)
      pre = substr(h, 1, p - 1)
    }
    sub(/ +$/, "", pre)
    depth = 0
    for (i = length(pre); i >= 1; i--) {
      c = substr(pre, i, 1)
      if (c == ">") depth++
      else if (c == "<" && depth > 0) depth--
      else if (depth == 0 && c !~ /[A-Za-z0-9_:~]/) break
    }
    pre = substr(pre, i + 1) tail
    if (pre ~ /^[A-Za-z_~:]/) return pre
    # A lambda at namespace scope: the variable that holds it.
    if (match(h, /[A-Za-z_][A-Za-z0-9_]* ?= ?\[/)) {
      pre = substr(h, RSTART, RLENGTH); sub(/ ?= ?\[$/, "", pre); return pre " (a lambda)"
    }
    pre = substr(h, 1, 60); sub(/ +$/, "", pre)
    return pre
  }
  # in_func, in_keep: the depth of the function body, or of the brace inside a signature, that the
  # scan is in; no signature is read there.
  function open_brace(    t) {
    depth++
    if (in_func || in_keep) return
    t = classify(head)
    if (t == "func") {
      in_func = depth; func_line = head_line ? head_line : FNR; func_name = name_of(head)
    }
    if (t == "keep") in_keep = depth; else reset_head()
  }
  function close_brace() {
    if (depth == 0) { unbalanced = 1; return }
    if (in_func == depth) {
      print FNR - func_line + 1, FILENAME ":" func_line, func_name
      in_func = 0; reset_head()
    } else if (in_keep == depth) {
      head = head "{}"; in_keep = 0
    } else if (!in_func && !in_keep) reset_head()
    depth--
  }
  function end_file() {
    if (FILENAME_prev != "" && (depth != 0 || unbalanced || in_comment || in_raw))
      print "function_lengths: " FILENAME_prev ": the braces do not balance (a brace in a" \
            " preprocessor branch?); its counts may be wrong" > "/dev/stderr"
    depth = 0; in_func = 0; in_keep = 0; unbalanced = 0; in_comment = 0; in_raw = 0; pp = 0
    reset_head()
  }
  FNR == 1 { end_file(); FILENAME_prev = FILENAME }
  {
    line = $0; n = length(line); i = 1
    if (!in_comment && !in_raw) {
      if (pp || line ~ /^[ \t]*#/) { pp = (line ~ /\\$/); next }
    }
    while (i <= n) {
      c = substr(line, i, 1)
      if (in_comment) {
        j = index(substr(line, i), "*/")
        if (j == 0) break
        i += j + 1; in_comment = 0; continue
      }
      if (in_raw) {
        j = index(substr(line, i), raw_end)
        if (j == 0) break
        i += j - 1 + length(raw_end); in_raw = 0
        if (!in_func && !in_keep) add_head("\"\"")
        continue
      }
      if (c == "/" && substr(line, i + 1, 1) == "/") break
      if (c == "/" && substr(line, i + 1, 1) == "*") { in_comment = 1; i += 2; continue }
      if (c == "\"" || c == "'\''") {
        # The identifier or number just before the quote: a raw string prefix, a digit separator.
        k = i - 1
        while (k >= 1 && substr(line, k, 1) ~ /[A-Za-z0-9_.]/) k--
        word = substr(line, k + 1, i - k - 1)
        if (c == "'\''" && word ~ /^[0-9]/) { i++; continue }
        if (c == "\"" && word ~ /^(u8|u|U|L)?R$/) {
          j = index(substr(line, i + 1), "(")
          if (j > 0) {
            raw_end = ")" substr(line, i + 1, j - 1) "\""
            in_raw = 1; i += j + 1; continue
          }
        }
        for (j = i + 1; j <= n; j++) {
          d = substr(line, j, 1)
          if (d == "\\") j++
          else if (d == c) break
        }
        if (!in_func && !in_keep) add_head(c c)
        i = j + 1; continue
      }
      if (c == "{") open_brace()
      else if (c == "}") close_brace()
      else if (!in_func && !in_keep) {
        if (c == ";") reset_head()
        else if (c == ":" && substr(line, i + 1, 1) != ":" &&
                 head ~ /^(public|private|protected) ?$/)
          reset_head()
        else if (c == " " || c == "\t") add_head(" ")
        else add_head(c)
      }
      i++
    }
    if (!in_func && !in_keep) {
      # A line that is one macro call, like X_LIST(DECLARE), ends a statement without a `;`.
      if (head ~ /^[A-Z][A-Z0-9_]*\(.*\) ?$/ && count(head, "\\(") == count(head, "\\)"))
        reset_head()
      else add_head(" ")
    }
  }
  END { end_file() }
' "${files[@]}")"

total="$(printf '%s\n' "$list" | grep -c . || true)"
long="$(printf '%s\n' "$list" | awk -v max="$max" '$1 > max' | sort -k1,1nr -k2,2 || true)"
if [ -n "$long" ]; then
  printf '%s\n' "$long"
  echo "function_lengths: $(printf '%s\n' "$long" | wc -l) of $total functions are longer than" \
       "$max lines" >&2
  exit 1
fi
echo "function_lengths: $total functions in ${#files[@]} files, none longer than $max lines"
