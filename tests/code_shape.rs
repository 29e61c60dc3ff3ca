//! The codebase's shape, checked: no function over [`MAX_FN_LINES`] lines outside tests,
//! and no import cycle between the modules of any crate.
//!
//! Both read the sources with `syn` (the Rust parser proc macros use), so comments,
//! strings and doc text never count as code. Test code — `tests/` folders, benches,
//! items under `#[cfg(test)]` and `#[test]` functions — is left out of both checks.
//!
//! A module here is a file (`a/b.rs` or `a/b/mod.rs` is `a::b`). Module `m` depends on
//! module `t` when `m` names a path `crate::…`, `super::…` or `self::…` that leads into
//! `t`. A dependency of `a::x` on `b::y` is an edge between the siblings `a` and `b`
//! (their common parent's children): a parent using its children, or a child its
//! ancestors, is not an edge. A cycle is any strongly connected set of siblings.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use proc_macro2::{Delimiter, TokenStream, TokenTree};

/// The longest function allowed outside tests, in lines from `fn` to its closing brace.
const MAX_FN_LINES: usize = 120;

/// Library and binary source roots of every crate, relative to the workspace.
const SOURCE_ROOTS: &[&str] = &[
    "protocol/src",
    "protocol/shm/src",
    "firmware/src",
    "firmware/image/src",
    "host-sim/src",
    "host-sim/examples",
    "tests/src",
    "tests/bin",
];

/// The crate roots whose module graph must be acyclic (a `lib.rs` each).
const LIBRARY_ROOTS: &[&str] = &[
    "protocol/src",
    "protocol/shm/src",
    "firmware/src",
    "firmware/image/src",
    "host-sim/src",
    "tests/src",
];

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.map(|e| e.expect("read_dir entry").path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

fn parse(path: &Path) -> syn::File {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    syn::parse_file(&text).unwrap_or_else(|e| {
        let at = e.span().start();
        panic!("{}:{}:{}: {e}", path.display(), at.line, at.column + 1)
    })
}

/// `#[cfg(test)]` (also inside `any(..)`/`all(..)`) or `#[test]`.
fn is_test(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        if a.path().is_ident("test") {
            return true;
        }
        a.path().is_ident("cfg")
            && a.meta.require_list().is_ok_and(|l| {
                l.tokens
                    .clone()
                    .into_iter()
                    .any(|t| matches!(&t, TokenTree::Ident(i) if i == "test"))
            })
    })
}

// ---------------------------------------------------------------------------
// function length

struct LongFn {
    file: PathBuf,
    line: usize,
    name: String,
    lines: usize,
}

fn lines_of(start: proc_macro2::Span, end: proc_macro2::Span) -> (usize, usize) {
    let (a, b) = (start.start().line, end.end().line);
    (a, b - a + 1)
}

fn check_sig(file: &Path, sig: &syn::Signature, block: &syn::Block, out: &mut Vec<LongFn>) {
    let (line, lines) = lines_of(sig.fn_token.span, block.brace_token.span.close());
    if lines > MAX_FN_LINES {
        out.push(LongFn {
            file: file.to_path_buf(),
            line,
            name: sig.ident.to_string(),
            lines,
        });
    }
    // Functions declared inside a body count on their own as well.
    for stmt in &block.stmts {
        if let syn::Stmt::Item(item) = stmt {
            long_fns_in(file, std::slice::from_ref(item), out);
        }
    }
}

fn long_fns_in(file: &Path, items: &[syn::Item], out: &mut Vec<LongFn>) {
    for item in items {
        match item {
            syn::Item::Fn(f) if !is_test(&f.attrs) => check_sig(file, &f.sig, &f.block, out),
            syn::Item::Impl(i) if !is_test(&i.attrs) => {
                for it in &i.items {
                    if let syn::ImplItem::Fn(f) = it
                        && !is_test(&f.attrs)
                    {
                        check_sig(file, &f.sig, &f.block, out);
                    }
                }
            }
            syn::Item::Trait(t) if !is_test(&t.attrs) => {
                for it in &t.items {
                    if let syn::TraitItem::Fn(f) = it
                        && let Some(block) = &f.default
                        && !is_test(&f.attrs)
                    {
                        check_sig(file, &f.sig, block, out);
                    }
                }
            }
            syn::Item::Mod(m) if !is_test(&m.attrs) => {
                if let Some((_, items)) = &m.content {
                    long_fns_in(file, items, out);
                }
            }
            _ => {}
        }
    }
}

fn long_functions(roots: &[PathBuf]) -> Vec<LongFn> {
    let mut out = Vec::new();
    for root in roots {
        let mut files = Vec::new();
        rust_files(root, &mut files);
        for file in files {
            let ast = parse(&file);
            long_fns_in(&file, &ast.items, &mut out);
        }
    }
    out
}

#[test]
fn no_function_outside_tests_is_longer_than_120_lines() {
    let ws = workspace();
    let roots: Vec<PathBuf> = SOURCE_ROOTS.iter().map(|r| ws.join(r)).collect();
    let long = long_functions(&roots);
    let list: Vec<String> = long
        .iter()
        .map(|f| {
            let rel = f.file.strip_prefix(&ws).unwrap_or(&f.file);
            format!(
                "  {}:{} fn {} is {} lines",
                rel.display(),
                f.line,
                f.name,
                f.lines
            )
        })
        .collect();
    assert!(
        list.is_empty(),
        "functions over {MAX_FN_LINES} lines:\n{}",
        list.join("\n")
    );
}

#[test]
fn the_function_length_check_finds_a_long_function() {
    let dir = tempfile::tempdir().expect("temp dir");
    let body: String = (0..MAX_FN_LINES)
        .map(|i| format!("    let _x{i} = {i};\n"))
        .collect();
    let src = format!(
        "fn short() {{}}\nfn long() {{\n{body}}}\n#[cfg(test)]\nmod tests {{ fn long_test() {{\n{body}}} }}\n\
         impl S {{ fn long_method(&self) {{\n{body}}} }}\n"
    );
    std::fs::write(dir.path().join("lib.rs"), src).expect("write");
    let long = long_functions(&[dir.path().to_path_buf()]);
    let names: Vec<&str> = long.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["long", "long_method"]);
    assert_eq!(long[0].lines, MAX_FN_LINES + 2);
}

// ---------------------------------------------------------------------------
// module cycles

type ModPath = Vec<String>;

/// Module path of a source file under a crate's `src`.
fn module_of(src: &Path, file: &Path) -> ModPath {
    let rel = file
        .strip_prefix(src)
        .expect("file under src")
        .with_extension("");
    let mut parts: ModPath = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|l| l == "mod" || l == "lib") {
        parts.pop();
    }
    parts
}

/// Every path `crate::…`, `super::…`, `self::…` in `tokens`, with `use` groups
/// (`crate::a::{b, c::d}`) expanded, as segment lists starting with that keyword.
fn paths_in(tokens: TokenStream, out: &mut Vec<Vec<String>>) {
    let toks: Vec<TokenTree> = tokens.into_iter().collect();
    let mut i = 0;
    while i < toks.len() {
        match &toks[i] {
            TokenTree::Group(g) => paths_in(g.stream(), out),
            TokenTree::Ident(id)
                if ["crate", "super", "self"].contains(&id.to_string().as_str()) =>
            {
                let preceded_by_colons =
                    i >= 1 && matches!(&toks[i - 1], TokenTree::Punct(p) if p.as_char() == ':');
                if !preceded_by_colons {
                    i = path_at(&toks, i, Vec::new(), out);
                    continue;
                }
            }
            _ => {}
        }
        i += 1;
    }
}

/// Reads the path starting at `toks[i]` (after `prefix`), pushes it (or each path of a
/// group), and returns the index after it.
fn path_at(
    toks: &[TokenTree],
    mut i: usize,
    mut path: Vec<String>,
    out: &mut Vec<Vec<String>>,
) -> usize {
    let is_colon =
        |t: Option<&TokenTree>| matches!(t, Some(TokenTree::Punct(p)) if p.as_char() == ':');
    loop {
        match toks.get(i) {
            Some(TokenTree::Ident(id)) => {
                path.push(id.to_string());
                i += 1;
            }
            Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Brace => {
                // a use group: each comma-separated entry continues the path
                let inner: Vec<TokenTree> = g.stream().into_iter().collect();
                let mut j = 0;
                while j < inner.len() {
                    j = path_at(&inner, j, path.clone(), out);
                    while j < inner.len()
                        && !matches!(&inner[j], TokenTree::Punct(p) if p.as_char() == ',')
                    {
                        j += 1;
                    }
                    j += 1;
                }
                return i + 1;
            }
            _ => break,
        }
        if is_colon(toks.get(i)) && is_colon(toks.get(i + 1)) {
            i += 2;
        } else {
            break;
        }
    }
    if !path.is_empty() {
        out.push(path);
    }
    i
}

fn non_test_tokens(items: &[syn::Item]) -> TokenStream {
    let mut ts = TokenStream::new();
    for item in items {
        let attrs: &[syn::Attribute] = match item {
            syn::Item::Mod(m) => &m.attrs,
            syn::Item::Fn(f) => &f.attrs,
            syn::Item::Use(u) => &u.attrs,
            syn::Item::Impl(i) => &i.attrs,
            _ => &[],
        };
        if !is_test(attrs) {
            ts.extend(quote::ToTokens::to_token_stream(item));
        }
    }
    ts
}

/// Sibling-level dependency edges of one crate (`src` holding `lib.rs`).
fn module_edges(src: &Path) -> BTreeMap<ModPath, BTreeSet<ModPath>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    // binaries are crates of their own
    files.retain(|f| {
        let rel = f.strip_prefix(src).expect("under src");
        !rel.starts_with("bin") && rel != Path::new("main.rs")
    });
    let modules: BTreeMap<ModPath, PathBuf> = files
        .iter()
        .map(|f| (module_of(src, f), f.clone()))
        .collect();
    let mut edges: BTreeMap<ModPath, BTreeSet<ModPath>> = BTreeMap::new();
    for (m, file) in &modules {
        let ast = parse(file);
        let mut paths = Vec::new();
        paths_in(non_test_tokens(&ast.items), &mut paths);
        for p in paths {
            let (mut target, rest): (ModPath, &[String]) = match p[0].as_str() {
                "crate" => (Vec::new(), &p[1..]),
                "self" => (m.clone(), &p[1..]),
                _ => {
                    let supers = p.iter().take_while(|s| *s == "super").count();
                    (m[..m.len().saturating_sub(supers)].to_vec(), &p[supers..])
                }
            };
            target.extend(rest.iter().cloned());
            while !target.is_empty() && !modules.contains_key(&target) {
                target.pop();
            }
            let common = m.iter().zip(&target).take_while(|(a, b)| a == b).count();
            if common == m.len() || common == target.len() {
                continue; // within one module, or between a module and its ancestor
            }
            edges
                .entry(m[..=common].to_vec())
                .or_default()
                .insert(target[..=common].to_vec());
        }
    }
    edges
}

/// The strongly connected sets of more than one module (Tarjan).
fn cycles(edges: &BTreeMap<ModPath, BTreeSet<ModPath>>) -> Vec<Vec<ModPath>> {
    struct Tarjan<'a> {
        edges: &'a BTreeMap<ModPath, BTreeSet<ModPath>>,
        index: BTreeMap<ModPath, usize>,
        low: BTreeMap<ModPath, usize>,
        stack: Vec<ModPath>,
        out: Vec<Vec<ModPath>>,
    }
    impl Tarjan<'_> {
        fn visit(&mut self, v: &ModPath) {
            let n = self.index.len();
            self.index.insert(v.clone(), n);
            self.low.insert(v.clone(), n);
            self.stack.push(v.clone());
            for w in self.edges.get(v).into_iter().flatten() {
                if !self.index.contains_key(w) {
                    self.visit(w);
                    let lw = self.low[w];
                    let lv = self.low.get_mut(v).expect("visited");
                    *lv = (*lv).min(lw);
                } else if self.stack.contains(w) {
                    let iw = self.index[w];
                    let lv = self.low.get_mut(v).expect("visited");
                    *lv = (*lv).min(iw);
                }
            }
            if self.low[v] == self.index[v] {
                let mut comp = Vec::new();
                while let Some(w) = self.stack.pop() {
                    let done = &w == v;
                    comp.push(w);
                    if done {
                        break;
                    }
                }
                if comp.len() > 1 {
                    comp.sort();
                    self.out.push(comp);
                }
            }
        }
    }
    let mut t = Tarjan {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        out: Vec::new(),
    };
    for v in edges.keys() {
        if !t.index.contains_key(v) {
            t.visit(v);
        }
    }
    t.out
}

fn describe(edges: &BTreeMap<ModPath, BTreeSet<ModPath>>, comp: &[ModPath]) -> String {
    let name = |m: &ModPath| m.join("::");
    comp.iter()
        .map(|a| {
            let to: Vec<String> = edges[a]
                .iter()
                .filter(|b| comp.contains(b))
                .map(name)
                .collect();
            format!("    {} -> {}", name(a), to.join(", "))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn no_crate_has_a_module_import_cycle() {
    let ws = workspace();
    let mut found = Vec::new();
    for root in LIBRARY_ROOTS {
        let edges = module_edges(&ws.join(root));
        for comp in cycles(&edges) {
            found.push(format!("  {root}:\n{}", describe(&edges, &comp)));
        }
    }
    assert!(
        found.is_empty(),
        "module import cycles:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_cycle_check_finds_a_cycle_through_a_use_group_and_a_path() {
    let dir = tempfile::tempdir().expect("temp dir");
    let src = dir.path();
    std::fs::create_dir_all(src.join("a")).expect("mkdir");
    std::fs::write(src.join("lib.rs"), "pub mod a; pub mod b; pub mod c;").expect("write");
    // a::x -> b (a use group), b -> c (a path in an expression), c -> a (super::)
    std::fs::write(src.join("a/mod.rs"), "pub mod x;").expect("write");
    std::fs::write(src.join("a/x.rs"), "use crate::{b::{self, Thing}, a};").expect("write");
    std::fs::write(src.join("b.rs"), "pub fn f() -> u32 { crate::c::G }").expect("write");
    std::fs::write(
        src.join("c.rs"),
        "pub const G: u32 = 1; use super::a::x;\n#[cfg(test)] mod tests { use crate::b; }",
    )
    .expect("write");
    let edges = module_edges(src);
    let found = cycles(&edges);
    let names: Vec<Vec<String>> = found
        .iter()
        .map(|c| c.iter().map(|m| m.join("::")).collect())
        .collect();
    assert_eq!(names, [["a", "b", "c"]]);
    // without the back edge there is none (a test module's use does not count)
    std::fs::write(
        src.join("c.rs"),
        "pub const G: u32 = 1;\n#[cfg(test)] mod tests { use crate::a; }",
    )
    .expect("write");
    assert!(cycles(&module_edges(src)).is_empty());
}
