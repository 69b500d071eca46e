//! Name matching as lensfun 0.3.4 does it: the case- and whitespace-insensitive comparison
//! (`_lf_strcmp`, `libs/lensfun/auxfun.cpp`), the word-based fuzzy score (`lfFuzzyStrCmp`) and
//! the focal-length / f-number ranges read from a lens's model name (`_lf_parse_lens_name`,
//! `libs/lensfun/lens.cpp`; the manual's "Declaring lenses" describes both).

use std::cmp::Ordering;

/// A name as `_lf_strcmp` sees it: leading and trailing whitespace dropped, every run of
/// whitespace one space, lower case.
///
/// ```
/// use luxcheck::lens::normalise_name;
/// assert_eq!(normalise_name("  NIKON   Corporation "), "nikon corporation");
/// ```
pub fn normalise_name(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ").to_lowercase()
}

/// `_lf_strcmp`: names compared after [`normalise_name`]; an empty name sorts first.
pub fn compare_names(a: &str, b: &str) -> Ordering {
    normalise_name(a).cmp(&normalise_name(b))
}

/// True when the two names are equal for `_lf_strcmp`.
pub fn same_name(a: &str, b: &str) -> bool {
    normalise_name(a) == normalise_name(b)
}

fn is_punct(c: char) -> bool {
    c.is_ascii_punctuation()
}

/// lensfun's word split (`lfFuzzyStrCmp::Split`): runs of digits and dots, runs of
/// punctuation, and runs of other characters, case-folded and sorted; single punctuation
/// characters and a lone "f" are dropped, except "+" and "*".
///
/// ```
/// use luxcheck::lens::fuzzy_words;
/// // The manual's example: "smc PENTAX-DA 12-24mm F4 ED AL [IF]".
/// assert_eq!(fuzzy_words("smc PENTAX-DA 12-24mm F4 ED AL [IF]"),
///            ["12", "24", "4", "al", "da", "ed", "if", "mm", "pentax", "smc"]);
/// ```
pub fn fuzzy_words(s: &str) -> Vec<String> {
    let chars: Vec<char> = s.chars().collect();
    let mut words = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        if chars[i].is_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        let first = chars[i];
        i += 1;
        if first.is_ascii_digit() {
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
        } else if is_punct(first) {
            while i < chars.len() && is_punct(chars[i]) {
                i += 1;
            }
        } else {
            while i < chars.len() && !chars[i].is_whitespace() && !chars[i].is_ascii_digit() && !is_punct(chars[i]) {
                i += 1;
            }
        }
        if i - start == 1 && (is_punct(first) || first.to_ascii_lowercase() == 'f') && first != '*' && first != '+' {
            continue;
        }
        words.push(chars[start..i].iter().collect::<String>().to_lowercase());
    }
    words.sort();
    words
}

/// `lfFuzzyStrCmp::Compare`: the score (0–100) of `candidate` against the words of `pattern`,
/// `200 · matched / (pattern words + candidate words)` (integer division). With `all_words`
/// every pattern word must occur in the candidate, else the score is 0 (lensfun's default
/// search; `LF_SEARCH_LOOSE` clears it).
///
/// ```
/// use luxcheck::lens::fuzzy_score;
/// assert_eq!(fuzzy_score("NIKON D1", "Nikon D1", true), 100);
/// assert_eq!(fuzzy_score("NIKON D1", "Nikon D1H", true), 85);
/// assert_eq!(fuzzy_score("NIKON D1H", "Nikon D1", true), 0);
/// ```
pub fn fuzzy_score(pattern: &str, candidate: &str, all_words: bool) -> i32 {
    fuzzy_score_words(&fuzzy_words(pattern), &fuzzy_words(candidate), all_words)
}

/// [`fuzzy_score`] on already split words (both sorted, as [`fuzzy_words`] returns them).
pub fn fuzzy_score_words(pattern: &[String], candidate: &[String], all_words: bool) -> i32 {
    if pattern.is_empty() || candidate.is_empty() {
        return 0;
    }
    let mut mi: usize = 0;
    let mut score = 0i32;
    for p in pattern {
        let old_mi = mi;
        let mut stopped_early = false;
        while mi < candidate.len() {
            match p.as_str().cmp(candidate[mi].as_str()) {
                Ordering::Equal => {
                    score += 1;
                    break;
                }
                Ordering::Less => {
                    if all_words {
                        return 0;
                    }
                    // lensfun: `mi = old_mi - 1`, then the `mi++` below restores old_mi.
                    stopped_early = true;
                    break;
                }
                Ordering::Greater => mi += 1,
            }
        }
        if all_words {
            if mi >= candidate.len() {
                return 0;
            }
            mi += 1;
        } else if stopped_early || mi >= candidate.len() {
            mi = old_mi;
        } else {
            mi += 1;
        }
    }
    score * 200 / (pattern.len() + candidate.len()) as i32
}

/// Focal-length range and smallest f-number written in a lens model name, as lensfun reads
/// them (`_lf_parse_lens_name`): the first of the patterns
/// `[min focal]-[max focal]mm f/[min aperture]-[max aperture]` (the `-max` parts, `mm` and
/// `f/`, `f`, `1/` or `1:` optional, a space before the f-number required),
/// `1:[min aperture]-[max aperture] [min focal]-[max focal]mm` and
/// `[min aperture]-[max aperture]/[min focal]-[max focal]` that matches. Each field is `None`
/// when its part is absent.
///
/// ```
/// use luxcheck::lens::parse_lens_name;
/// assert_eq!(parse_lens_name("Nikon AF-S DX Nikkor 18-55mm f/3.5-5.6G VR"), Some((Some(18.0), Some(55.0), Some(3.5))));
/// assert_eq!(parse_lens_name("Canon EF 50mm f/1.8 II"), Some((Some(50.0), None, Some(1.8))));
/// assert_eq!(parse_lens_name("Olympus Zuiko 2.8-3.5/25-45"), Some((Some(25.0), Some(45.0), Some(2.8))));
/// assert_eq!(parse_lens_name("Fisheye"), None);
/// ```
pub fn parse_lens_name(model: &str) -> Option<(Option<f64>, Option<f64>, Option<f64>)> {
    let s: Vec<char> = model.chars().collect();
    pattern_focal_first(&s).or_else(|| pattern_ratio_first(&s)).or_else(|| pattern_slash(&s))
}

/// `atof` of a `[0-9.]+` run: its longest prefix that is a decimal number (0 when none).
fn atof(chars: &[char]) -> f64 {
    let text: String = chars.iter().collect();
    let mut end = 0;
    let mut seen_dot = false;
    for (i, c) in text.char_indices() {
        if c.is_ascii_digit() {
            end = i + 1;
        } else if c == '.' && !seen_dot {
            seen_dot = true;
        } else {
            break;
        }
    }
    let prefix = &text[..end];
    prefix.parse::<f64>().unwrap_or(0.0)
}

fn span_while(s: &[char], from: usize, pred: impl Fn(char) -> bool) -> usize {
    let mut i = from;
    while i < s.len() && pred(s[i]) {
        i += 1;
    }
    i
}

fn digit_or_dot(c: char) -> bool {
    c.is_ascii_digit() || c == '.'
}

/// `-[0-9.]+` (with `first_digit`: `-[0-9]+[0-9.]*`) at `i`: the number's span, if present.
fn dash_number(s: &[char], i: usize, first_digit: bool) -> Option<(usize, usize)> {
    if i < s.len() && s[i] == '-' {
        let ok = i + 1 < s.len() && if first_digit { s[i + 1].is_ascii_digit() } else { digit_or_dot(s[i + 1]) };
        if ok {
            return Some((i + 1, span_while(s, i + 1, digit_or_dot)));
        }
    }
    None
}

fn starts_with_ci(s: &[char], i: usize, pat: &str) -> bool {
    let p: Vec<char> = pat.chars().collect();
    i + p.len() <= s.len() && s[i..i + p.len()].iter().zip(&p).all(|(a, b)| a.to_ascii_lowercase() == *b)
}

/// `([[:space:]]+|^)([0-9]+[0-9.]*)(-[0-9]+[0-9.]*)?(mm)?[[:space:]]+(f/|f|1/|1:)?([0-9.]+)(-[0-9.]+)?`
fn pattern_focal_first(s: &[char]) -> Option<(Option<f64>, Option<f64>, Option<f64>)> {
    for start in 0..s.len() {
        let i = if start == 0 && !s[0].is_whitespace() {
            0
        } else if s[start].is_whitespace() && (start == 0 || !s[start - 1].is_whitespace()) {
            span_while(s, start, char::is_whitespace)
        } else {
            continue;
        };
        if i >= s.len() || !s[i].is_ascii_digit() {
            continue;
        }
        let f_end = span_while(s, i, digit_or_dot);
        let min_f = atof(&s[i..f_end]);
        let mut j = f_end;
        let mut max_f = None;
        if let Some((a, b)) = dash_number(s, j, true) {
            max_f = Some(atof(&s[a..b]));
            j = b;
        }
        if starts_with_ci(s, j, "mm") {
            j += 2;
        }
        let k = span_while(s, j, char::is_whitespace);
        if k == j || k >= s.len() {
            continue;
        }
        // Optional prefix; POSIX takes the alternative giving the longest overall match.
        let mut best: Option<(usize, f64)> = None;
        for prefix in ["f/", "f", "1/", "1:", ""] {
            if !starts_with_ci(s, k, prefix) {
                continue;
            }
            let a0 = k + prefix.chars().count();
            let a1 = span_while(s, a0, digit_or_dot);
            if a1 == a0 {
                continue;
            }
            let end = dash_number(s, a1, false).map_or(a1, |(_, b)| b);
            if best.map_or(true, |(e, _)| end > e) {
                best = Some((end, atof(&s[a0..a1])));
            }
        }
        if let Some((_, aperture)) = best {
            return Some((Some(min_f), max_f, Some(aperture)));
        }
    }
    None
}

/// `[[:space:]]+1:([0-9.]+)(-[0-9.]+)?[[:space:]]+([0-9.]+)(-[0-9.]+)?(mm)?`
fn pattern_ratio_first(s: &[char]) -> Option<(Option<f64>, Option<f64>, Option<f64>)> {
    for start in 0..s.len() {
        if !s[start].is_whitespace() || (start > 0 && s[start - 1].is_whitespace()) {
            continue;
        }
        let i = span_while(s, start, char::is_whitespace);
        if !(i + 1 < s.len() && s[i] == '1' && s[i + 1] == ':') {
            continue;
        }
        let a0 = i + 2;
        let a1 = span_while(s, a0, digit_or_dot);
        if a1 == a0 {
            continue;
        }
        let j = dash_number(s, a1, false).map_or(a1, |(_, b)| b);
        let k = span_while(s, j, char::is_whitespace);
        if k == j {
            continue;
        }
        let f1 = span_while(s, k, digit_or_dot);
        if f1 == k {
            continue;
        }
        let max_f = dash_number(s, f1, false).map(|(a, b)| atof(&s[a..b]));
        return Some((Some(atof(&s[k..f1])), max_f, Some(atof(&s[a0..a1]))));
    }
    None
}

/// `([0-9.]+)(-[0-9.]+)?[[:space:]]*/[[:space:]]*([0-9.]+)(-[0-9.]+)?`
fn pattern_slash(s: &[char]) -> Option<(Option<f64>, Option<f64>, Option<f64>)> {
    for start in 0..s.len() {
        if !digit_or_dot(s[start]) {
            continue;
        }
        let a1 = span_while(s, start, digit_or_dot);
        let j = dash_number(s, a1, false).map_or(a1, |(_, b)| b);
        let k = span_while(s, j, char::is_whitespace);
        if k >= s.len() || s[k] != '/' {
            continue;
        }
        let f0 = span_while(s, k + 1, char::is_whitespace);
        let f1 = span_while(s, f0, digit_or_dot);
        if f1 == f0 {
            continue;
        }
        let max_f = dash_number(s, f1, false).map(|(a, b)| atof(&s[a..b]));
        return Some((Some(atof(&s[f0..f1])), max_f, Some(atof(&s[start..a1]))));
    }
    None
}
