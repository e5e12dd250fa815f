//! Lexer and parser for the LCM type language, with the checks `lcm-gen` makes.
//!
//! ```text
//! file     := ("package" NAME ("." NAME)* ";")? struct*
//! struct   := "struct" NAME "{" (const | member)* "}"
//! const    := "const" PRIM NAME "=" VALUE ("," NAME "=" VALUE)* ";"
//! member   := TYPE NAME dim* ("," NAME dim*)* ";"     TYPE := NAME ("." NAME)*
//! dim      := "[" (NUMBER | NAME) "]"
//! ```
//! Comments (`//` and `/* */`) before a struct or member, or after a member
//! on its line, become its documentation.

use crate::ast::{ConstValue, Constant, Dim, Member, Primitive, Schema, Struct, TypeRef};
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A schema problem, located in its file.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{}:{line}:{col}: {message}", file.display())]
pub struct SchemaError {
    pub file: PathBuf,
    pub line: usize,
    pub col: usize,
    pub message: String,
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Number(String),
    Punct(char),
    Eof,
}

#[derive(Debug, Clone)]
struct Comment {
    line: usize,
    text: String,
}

#[derive(Debug, Clone)]
struct Token {
    tok: Tok,
    line: usize,
    col: usize,
    comments: Vec<Comment>,
}

struct Lexer<'a> {
    src: &'a [u8],
    pos: usize,
    line: usize,
    col: usize,
    file: &'a Path,
}

impl<'a> Lexer<'a> {
    fn error(&self, message: impl Into<String>) -> SchemaError {
        SchemaError { file: self.file.to_path_buf(), line: self.line, col: self.col, message: message.into() }
    }

    fn peek(&self, ahead: usize) -> Option<u8> {
        self.src.get(self.pos + ahead).copied()
    }

    fn bump(&mut self) -> Option<u8> {
        let c = self.peek(0)?;
        self.pos += 1;
        if c == b'\n' {
            self.line += 1;
            self.col = 1;
        } else {
            self.col += 1;
        }
        Some(c)
    }

    fn comment(&mut self) -> Result<Option<Comment>, SchemaError> {
        let line = self.line;
        let start = self.pos;
        match (self.peek(0), self.peek(1)) {
            (Some(b'/'), Some(b'/')) => {
                while self.peek(0).is_some_and(|c| c != b'\n') {
                    self.bump();
                }
                let raw = String::from_utf8_lossy(&self.src[start + 2..self.pos]);
                Ok(Some(Comment { line, text: raw.trim_start_matches('/').trim().to_string() }))
            }
            (Some(b'/'), Some(b'*')) => {
                self.bump();
                self.bump();
                loop {
                    match (self.peek(0), self.peek(1)) {
                        (Some(b'*'), Some(b'/')) => break,
                        (None, _) => return Err(self.error("comment opened with /* is never closed")),
                        _ => {
                            self.bump();
                        }
                    }
                }
                let raw = String::from_utf8_lossy(&self.src[start + 2..self.pos]).to_string();
                self.bump();
                self.bump();
                Ok(Some(Comment { line, text: clean_block_comment(&raw) }))
            }
            _ => Ok(None),
        }
    }

    fn next_token(&mut self) -> Result<Token, SchemaError> {
        let mut comments = Vec::new();
        loop {
            while self.peek(0).is_some_and(|c| c.is_ascii_whitespace()) {
                self.bump();
            }
            match self.comment()? {
                Some(c) => comments.push(c),
                None => break,
            }
        }
        let (line, col) = (self.line, self.col);
        let Some(c) = self.peek(0) else {
            return Ok(Token { tok: Tok::Eof, line, col, comments });
        };
        let start = self.pos;
        let tok = if c.is_ascii_alphabetic() || c == b'_' {
            while self.peek(0).is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_') {
                self.bump();
            }
            Tok::Ident(String::from_utf8_lossy(&self.src[start..self.pos]).into_owned())
        } else if c.is_ascii_digit()
            || (c == b'-' && self.peek(1).is_some_and(|d| d.is_ascii_digit() || d == b'.'))
            || c == b'.' && self.peek(1).is_some_and(|d| d.is_ascii_digit())
        {
            self.bump();
            while let Some(d) = self.peek(0) {
                let prev = self.src[self.pos - 1];
                let exponent_sign =
                    (d == b'+' || d == b'-') && matches!(prev, b'e' | b'E') && !is_hex(&self.src[start..self.pos]);
                if d.is_ascii_alphanumeric() || d == b'.' || exponent_sign {
                    self.bump();
                } else {
                    break;
                }
            }
            Tok::Number(String::from_utf8_lossy(&self.src[start..self.pos]).into_owned())
        } else if b"{}[];,=.".contains(&c) {
            self.bump();
            Tok::Punct(c as char)
        } else {
            return Err(self.error(format!("unexpected character '{}'", c as char)));
        };
        Ok(Token { tok, line, col, comments })
    }
}

fn is_hex(s: &[u8]) -> bool {
    let s = s.strip_prefix(b"-").unwrap_or(s);
    s.starts_with(b"0x") || s.starts_with(b"0X")
}

fn clean_block_comment(raw: &str) -> String {
    raw.lines()
        .map(|l| l.trim().trim_start_matches('*').trim())
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("\n")
}

fn join_docs(comments: &[Comment]) -> Option<String> {
    let text: Vec<&str> = comments.iter().map(|c| c.text.as_str()).filter(|t| !t.is_empty()).collect();
    (!text.is_empty()).then(|| text.join("\n"))
}

/// Parses an integer token as `lcm-gen` does: decimal or `0x` hexadecimal, optionally negative.
pub fn parse_int(token: &str) -> Option<i64> {
    let (neg, body) = match token.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, token),
    };
    let magnitude = if let Some(hex) = body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
        i128::from_str_radix(hex, 16).ok()?
    } else {
        body.parse::<i128>().ok()?
    };
    i64::try_from(if neg { -magnitude } else { magnitude }).ok()
}

struct Parser<'a> {
    lexer: Lexer<'a>,
    current: Token,
}

impl<'a> Parser<'a> {
    fn new(src: &'a str, file: &'a Path) -> Result<Self, SchemaError> {
        let mut lexer = Lexer { src: src.as_bytes(), pos: 0, line: 1, col: 1, file };
        let current = lexer.next_token()?;
        Ok(Parser { lexer, current })
    }

    fn error_at(&self, tok: &Token, message: impl Into<String>) -> SchemaError {
        SchemaError { file: self.lexer.file.to_path_buf(), line: tok.line, col: tok.col, message: message.into() }
    }

    fn error(&self, message: impl Into<String>) -> SchemaError {
        self.error_at(&self.current, message)
    }

    fn advance(&mut self) -> Result<Token, SchemaError> {
        let next = self.lexer.next_token()?;
        Ok(std::mem::replace(&mut self.current, next))
    }

    fn describe(tok: &Tok) -> String {
        match tok {
            Tok::Ident(s) => format!("'{s}'"),
            Tok::Number(s) => format!("number {s}"),
            Tok::Punct(c) => format!("'{c}'"),
            Tok::Eof => "end of file".into(),
        }
    }

    fn expect_punct(&mut self, c: char) -> Result<Token, SchemaError> {
        if self.current.tok == Tok::Punct(c) {
            self.advance()
        } else {
            Err(self.error(format!("expected '{c}', found {}", Self::describe(&self.current.tok))))
        }
    }

    fn expect_ident(&mut self, what: &str) -> Result<(String, Token), SchemaError> {
        match &self.current.tok {
            Tok::Ident(s) => {
                let s = s.clone();
                Ok((s, self.advance()?))
            }
            other => Err(self.error(format!("expected {what}, found {}", Self::describe(other)))),
        }
    }

    fn is_punct(&self, c: char) -> bool {
        self.current.tok == Tok::Punct(c)
    }

    fn is_keyword(&self, kw: &str) -> bool {
        matches!(&self.current.tok, Tok::Ident(s) if s == kw)
    }

    fn dotted_name(&mut self, what: &str) -> Result<(String, Token), SchemaError> {
        let (mut name, first) = self.expect_ident(what)?;
        while self.is_punct('.') {
            self.advance()?;
            let (part, _) = self.expect_ident(what)?;
            name.push('.');
            name.push_str(&part);
        }
        Ok((name, first))
    }

    fn file(&mut self) -> Result<Vec<ParsedStruct>, SchemaError> {
        let mut package = String::new();
        if self.is_keyword("package") {
            self.advance()?;
            package = self.dotted_name("a package name")?.0;
            self.expect_punct(';')?;
        }
        let mut structs = Vec::new();
        while self.current.tok != Tok::Eof {
            if self.is_keyword("enum") {
                return Err(
                    self.error("enums are not supported (lcm-gen 1.3 deprecates them): use a const int8_t per value")
                );
            }
            if !self.is_keyword("struct") {
                return Err(self.error(format!("expected 'struct', found {}", Self::describe(&self.current.tok))));
            }
            structs.push(self.structure(&package)?);
        }
        Ok(structs)
    }

    /// Parses one struct; member type names come back unresolved with their tokens.
    fn structure(&mut self, package: &str) -> Result<ParsedStruct, SchemaError> {
        let kw = self.advance()?;
        let doc = join_docs(&kw.comments);
        let (name, _) = self.expect_ident("a struct name")?;
        self.expect_punct('{')?;
        let mut s = Struct {
            package: package.to_string(),
            name,
            doc,
            members: Vec::new(),
            constants: Vec::new(),
            file: self.lexer.file.to_path_buf(),
            line: kw.line,
        };
        let mut type_tokens = Vec::new();
        while !self.is_punct('}') {
            if self.current.tok == Tok::Eof {
                return Err(self.error(format!("struct {} is not closed with '}}'", s.name)));
            }
            if self.is_keyword("const") {
                self.constants(&mut s)?;
            } else {
                self.members(&mut s, &mut type_tokens)?;
            }
        }
        self.advance()?;
        Ok((s, type_tokens))
    }

    /// Takes the comments on `line` from the next token: a trailing comment.
    fn trailing_comments(&mut self, line: usize) -> Vec<Comment> {
        let (same, rest): (Vec<_>, Vec<_>) =
            std::mem::take(&mut self.current.comments).into_iter().partition(|c| c.line == line);
        self.current.comments = rest;
        same
    }

    fn constants(&mut self, s: &mut Struct) -> Result<(), SchemaError> {
        let kw = self.advance()?;
        let mut leading = kw.comments.clone();
        let (ty_name, ty_tok) = self.expect_ident("a constant's type")?;
        let ty = Primitive::from_lcm_name(&ty_name)
            .filter(|p| !matches!(p, Primitive::String | Primitive::Boolean))
            .ok_or_else(|| {
                self.error_at(&ty_tok, format!("constant type must be an integer, float or double, not '{ty_name}'"))
            })?;
        let mut declared = Vec::new();
        loop {
            let (name, _) = self.expect_ident("a constant name")?;
            self.expect_punct('=')?;
            let value_tok = self.advance()?;
            let Tok::Number(text) = &value_tok.tok else {
                return Err(self.error_at(&value_tok, format!("constant {name} needs a numeric value")));
            };
            let value = const_value(ty, text).ok_or_else(|| {
                self.error_at(
                    &value_tok,
                    format!("'{text}' is not a valid {} value for constant {name}", ty.lcm_name()),
                )
            })?;
            declared.push(Constant { name, ty, value, doc: None });
            if self.is_punct(',') {
                self.advance()?;
            } else {
                break;
            }
        }
        let semi = self.expect_punct(';')?;
        leading.extend(self.trailing_comments(semi.line));
        let doc = join_docs(&leading);
        for mut c in declared {
            if s.constants.iter().any(|k| k.name == c.name) || s.member(&c.name).is_some() {
                return Err(self.error_at(&kw, format!("'{}' is declared twice in {}", c.name, s.name)));
            }
            c.doc = doc.clone();
            s.constants.push(c);
        }
        Ok(())
    }

    fn members(&mut self, s: &mut Struct, type_tokens: &mut Vec<(String, Token)>) -> Result<(), SchemaError> {
        let leading = self.current.comments.clone();
        let (ty_name, ty_tok) = self.dotted_name("a member type")?;
        let mut declared = Vec::new();
        loop {
            let (name, name_tok) = self.expect_ident("a member name")?;
            let mut dims = Vec::new();
            while self.is_punct('[') {
                self.advance()?;
                let size_tok = self.advance()?;
                let dim = match &size_tok.tok {
                    Tok::Number(text) => {
                        let size = parse_int(text).and_then(|v| usize::try_from(v).ok()).ok_or_else(|| {
                            self.error_at(&size_tok, format!("array size '{text}' is not a non-negative integer"))
                        })?;
                        Dim::Const { size, token: text.clone() }
                    }
                    Tok::Ident(member) => Dim::Var { member: member.clone() },
                    other => {
                        return Err(self
                            .error_at(&size_tok, format!("expected an array size, found {}", Self::describe(other))))
                    }
                };
                dims.push(dim);
                self.expect_punct(']')?;
            }
            declared.push((name, dims, name_tok));
            if self.is_punct(',') {
                self.advance()?;
            } else {
                break;
            }
        }
        let semi = self.expect_punct(';')?;
        let mut comments = leading;
        comments.extend(self.trailing_comments(semi.line));
        let doc = join_docs(&comments);
        for (name, dims, name_tok) in declared {
            if s.member(&name).is_some() || s.constants.iter().any(|c| c.name == name) {
                return Err(self.error_at(&name_tok, format!("'{name}' is declared twice in {}", s.name)));
            }
            let ty = match Primitive::from_lcm_name(&ty_name) {
                Some(p) => TypeRef::Primitive(p),
                None => TypeRef::Struct(ty_name.clone()),
            };
            s.members.push(Member { name, ty, dims, doc: doc.clone(), line: name_tok.line });
            type_tokens.push((ty_name.clone(), ty_tok.clone()));
        }
        Ok(())
    }
}

fn const_value(ty: Primitive, text: &str) -> Option<ConstValue> {
    match ty {
        Primitive::Float | Primitive::Double => {
            let v = match parse_int(text) {
                Some(i) => i as f64,
                None => text.parse::<f64>().ok()?,
            };
            v.is_finite().then_some(ConstValue::Float(v))
        }
        _ => {
            let v = parse_int(text)?;
            let fits = match ty {
                Primitive::Int8 => i8::try_from(v).is_ok(),
                Primitive::Byte => u8::try_from(v).is_ok(),
                Primitive::Int16 => i16::try_from(v).is_ok(),
                Primitive::Int32 => i32::try_from(v).is_ok(),
                _ => true,
            };
            fits.then_some(ConstValue::Int(v))
        }
    }
}

/// Parses one source text; `file` labels errors. References are not checked
/// until [`build_schema`] sees every file.
/// A struct as parsed, with the names of the types its members use and where each was written
/// (resolved against the whole schema once every file is read).
type ParsedStruct = (Struct, Vec<(String, Token)>);

fn parse_source(src: &str, file: &Path) -> Result<Vec<ParsedStruct>, SchemaError> {
    Parser::new(src, file)?.file()
}

/// Parses and checks a set of sources, given as `(file label, text)`.
pub fn parse_sources<'a>(sources: impl IntoIterator<Item = (&'a Path, &'a str)>) -> Result<Schema, SchemaError> {
    let mut parsed = Vec::new();
    for (file, src) in sources {
        parsed.extend(parse_source(src, file)?);
    }
    build_schema(parsed)
}

/// Parses one source text (label `file` in errors) into a checked schema.
pub fn parse_str(src: &str, file: &str) -> Result<Schema, SchemaError> {
    parse_sources([(Path::new(file), src)])
}

/// Reads one `.lcm` file, with a located error when it cannot.
pub fn read_source(path: &Path) -> Result<String, SchemaError> {
    std::fs::read_to_string(path).map_err(|e| SchemaError {
        file: path.to_path_buf(),
        line: 0,
        col: 0,
        message: format!("cannot read: {e}"),
    })
}

/// Reads, parses and checks `.lcm` files.
pub fn parse_files<P: AsRef<Path>>(paths: &[P]) -> Result<Schema, SchemaError> {
    let mut texts = Vec::new();
    for p in paths {
        let p = p.as_ref();
        texts.push((p.to_path_buf(), read_source(p)?));
    }
    parse_sources(texts.iter().map(|(p, t)| (p.as_path(), t.as_str())))
}

fn build_schema(parsed: Vec<ParsedStruct>) -> Result<Schema, SchemaError> {
    let names: HashSet<String> = parsed.iter().map(|(s, _)| s.full_name()).collect();
    let mut seen = HashSet::new();
    let mut structs = Vec::new();
    for (mut s, type_tokens) in parsed {
        let at =
            |tok: &Token, message: String| SchemaError { file: s.file.clone(), line: tok.line, col: tok.col, message };
        if !seen.insert(s.full_name()) {
            return Err(SchemaError {
                file: s.file.clone(),
                line: s.line,
                col: 1,
                message: format!("struct {} is defined twice", s.full_name()),
            });
        }
        for (i, (written, tok)) in type_tokens.iter().enumerate() {
            if let TypeRef::Struct(name) = &s.members[i].ty {
                let full = if name.contains('.') || s.package.is_empty() {
                    name.clone()
                } else {
                    format!("{}.{}", s.package, name)
                };
                if !names.contains(&full) {
                    return Err(at(
                        tok,
                        format!(
                            "unknown type '{written}' (looked for struct {full}); is its .lcm file among the inputs?"
                        ),
                    ));
                }
                s.members[i].ty = TypeRef::Struct(full);
            }
        }
        check_dims(&s).map_err(|(line, message)| SchemaError { file: s.file.clone(), line, col: 1, message })?;
        structs.push(s);
    }
    Ok(Schema::from_structs(structs))
}

/// A variable dimension must name an earlier scalar integer member.
fn check_dims(s: &Struct) -> Result<(), (usize, String)> {
    for (i, m) in s.members.iter().enumerate() {
        for d in &m.dims {
            let Dim::Var { member } = d else { continue };
            let Some(len) = s.members[..i].iter().find(|x| &x.name == member) else {
                return Err((
                    m.line,
                    format!("array '{}' is sized by '{member}', which is not a member declared before it", m.name),
                ));
            };
            let is_int = matches!(len.ty, TypeRef::Primitive(p) if p.is_integer());
            if !is_int || !len.dims.is_empty() {
                return Err((
                    m.line,
                    format!("array '{}' is sized by '{member}', which is not a scalar integer", m.name),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_everything_the_language_has() {
        let schema = parse_str(
            r#"package a.b;
            /** A doc. */
            struct s_t {
                const int8_t X = -1, Y = 0x10; // two constants
                const double PI = 3.14159;
                int32_t n;        // how many
                double v[n][3];
                string names[2];
                s2_t inner;
            }
            struct s2_t { boolean ok; byte raw[0x4]; }"#,
            "t.lcm",
        )
        .unwrap();
        let s = schema.get("a.b.s_t").unwrap();
        assert_eq!(s.doc.as_deref(), Some("A doc."));
        assert_eq!(s.constants.len(), 3);
        assert_eq!(s.constants[1].value, ConstValue::Int(16));
        assert_eq!(s.constants[0].doc.as_deref(), Some("two constants"));
        assert_eq!(s.member("n").unwrap().doc.as_deref(), Some("how many"));
        assert_eq!(
            s.member("v").unwrap().dims,
            vec![Dim::Var { member: "n".into() }, Dim::Const { size: 3, token: "3".into() }]
        );
        assert_eq!(s.member("inner").unwrap().ty, TypeRef::Struct("a.b.s2_t".into()));
        let s2 = schema.get("a.b.s2_t").unwrap();
        assert_eq!(s2.member("raw").unwrap().dims, vec![Dim::Const { size: 4, token: "0x4".into() }]);
    }

    fn err(src: &str) -> String {
        parse_str(src, "bad.lcm").unwrap_err().to_string()
    }

    #[test]
    fn errors_say_where_and_what() {
        assert_eq!(err("struct a { int32_t x }"), "bad.lcm:1:22: expected ';', found '}'");
        assert!(err("struct a { foo_t x; }").contains("unknown type 'foo_t'"));
        assert!(err("struct a { int32_t x[n]; int32_t n; }").contains("not a member declared before it"));
        assert!(err("struct a { double n; int32_t x[n]; }").contains("not a scalar integer"));
        assert!(err("struct a { int32_t x; int8_t x; }").contains("declared twice"));
        assert!(err("struct a { const int8_t X = 300; }").contains("not a valid int8_t value"));
        assert!(err("struct a { /* open").contains("never closed"));
        assert!(err("struct a {} struct a {}").contains("defined twice"));
        assert!(err("enum e { A }").contains("enums are not supported"));
        assert!(err("struct a { int32_t x[-1]; }").contains("not a non-negative integer"));
    }
}
