//! Reading a TOML table field by field while collecting every mistake: wrong types, values out of
//! range, choices not on the list, missing required fields and unknown fields, each naming its
//! dotted path, what was given and what is allowed.

use serde::Serialize;

use crate::error::Mistake;

/// The mistakes found so far.
#[derive(Debug, Default)]
pub struct Check {
    /// In the order found.
    pub mistakes: Vec<Mistake>,
}

impl Check {
    /// Records a mistake.
    pub fn push(&mut self, path: &str, given: impl Into<String>, allowed: impl Into<String>) {
        self.mistakes.push(Mistake { path: path.to_string(), given: given.into(), allowed: allowed.into() });
    }
}

/// A value as the file wrote it, shortened for messages.
pub fn show(v: &toml::Value) -> String {
    let s = match v {
        toml::Value::Table(_) => "a table".to_string(),
        other => other.to_string(),
    };
    if s.chars().count() > 60 {
        format!("{}...", s.chars().take(57).collect::<String>())
    } else {
        s
    }
}

/// What a number must be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// Finite.
    Finite,
    /// Finite and > 0.
    Positive,
    /// Finite and >= 0.
    NonNegative,
    /// > 0, `inf` allowed (limits).
    PositiveOrInf,
}

impl Rule {
    fn ok(self, x: f64) -> bool {
        match self {
            Rule::Finite => x.is_finite(),
            Rule::Positive => x.is_finite() && x > 0.0,
            Rule::NonNegative => x.is_finite() && x >= 0.0,
            Rule::PositiveOrInf => x > 0.0 && !x.is_nan(),
        }
    }

    fn text(self) -> &'static str {
        match self {
            Rule::Finite => "a finite number",
            Rule::Positive => "a finite number > 0",
            Rule::NonNegative => "a finite number >= 0",
            Rule::PositiveOrInf => "a number > 0 (inf for none)",
        }
    }
}

/// One number for every joint (or parameter), or one per joint.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PerJoint {
    /// The same value everywhere.
    One(f64),
    /// One value each.
    Each(Vec<f64>),
}

impl PerJoint {
    /// The values for `n` entries, or `None` when a list has another length.
    pub fn resolve(&self, n: usize) -> Option<Vec<f64>> {
        match self {
            PerJoint::One(x) => Some(vec![*x; n]),
            PerJoint::Each(v) => (v.len() == n).then(|| v.clone()),
        }
    }

    /// The text of a length mistake.
    pub fn given_len(&self) -> String {
        match self {
            PerJoint::One(_) => "one number".into(),
            PerJoint::Each(v) => format!("{} numbers", v.len()),
        }
    }
}

/// A symmetric positive definite gain: a number (`g I`), a list (diagonal) or a matrix.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum GainSpec {
    /// `g I`.
    Scalar(f64),
    /// `diag(d)`.
    Diagonal(Vec<f64>),
    /// A full matrix, row by row.
    Full(Vec<Vec<f64>>),
}

/// A table being read, with its dotted path.
#[derive(Clone, Copy, Debug)]
pub struct Section<'a> {
    /// Its path (`""` for the top level).
    pub path: &'a str,
    /// Its contents.
    pub table: &'a toml::Table,
}

/// The dotted path of `key` in section `path`.
pub fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn number_of(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

impl<'a> Section<'a> {
    /// The section `table` at `path`.
    pub fn new(path: &'a str, table: &'a toml::Table) -> Self {
        Section { path, table }
    }

    /// The dotted path of `key`.
    pub fn at(&self, key: &str) -> String {
        join(self.path, key)
    }

    /// Records every key not in `allowed` as a mistake.
    pub fn unknown(&self, c: &mut Check, allowed: &[&str]) {
        for (k, v) in self.table {
            if !allowed.contains(&k.as_str()) {
                c.push(&self.at(k), format!("{} (an unknown field)", show(v)), format!("the fields {}", allowed.join(", ")));
            }
        }
    }

    /// The raw value of `key`.
    pub fn get(&self, key: &str) -> Option<&'a toml::Value> {
        self.table.get(key)
    }

    /// Whether `key` is present.
    pub fn has(&self, key: &str) -> bool {
        self.table.contains_key(key)
    }

    /// A number, if present.
    pub fn number(&self, c: &mut Check, key: &str, rule: Rule) -> Option<f64> {
        let v = self.get(key)?;
        match number_of(v) {
            Some(x) if rule.ok(x) => Some(x),
            _ => {
                c.push(&self.at(key), show(v), rule.text());
                None
            }
        }
    }

    /// A number that must be present.
    pub fn required_number(&self, c: &mut Check, key: &str, rule: Rule) -> Option<f64> {
        if !self.has(key) {
            c.push(&self.at(key), "nothing", format!("{} (required)", rule.text()));
            return None;
        }
        self.number(c, key, rule)
    }

    /// A whole number `>= min`, if present.
    pub fn integer(&self, c: &mut Check, key: &str, min: i64) -> Option<i64> {
        let v = self.get(key)?;
        match v {
            toml::Value::Integer(i) if *i >= min => Some(*i),
            _ => {
                c.push(&self.at(key), show(v), format!("a whole number >= {min}"));
                None
            }
        }
    }

    /// A string, if present.
    pub fn string(&self, c: &mut Check, key: &str) -> Option<String> {
        let v = self.get(key)?;
        match v {
            toml::Value::String(s) => Some(s.clone()),
            _ => {
                c.push(&self.at(key), show(v), "a string");
                None
            }
        }
    }

    /// A boolean, if present.
    pub fn boolean(&self, c: &mut Check, key: &str) -> Option<bool> {
        let v = self.get(key)?;
        match v {
            toml::Value::Boolean(b) => Some(*b),
            _ => {
                c.push(&self.at(key), show(v), "true or false");
                None
            }
        }
    }

    /// One of `choices`, if present.
    pub fn choice(&self, c: &mut Check, key: &str, choices: &[&str]) -> Option<String> {
        let v = self.get(key)?;
        let list = choices.iter().map(|s| format!("\"{s}\"")).collect::<Vec<_>>().join(", ");
        match v {
            toml::Value::String(s) if choices.contains(&s.as_str()) => Some(s.clone()),
            _ => {
                c.push(&self.at(key), show(v), format!("one of {list}"));
                None
            }
        }
    }

    /// A kind of the registry named at `key`, if present (`required`: a missing one is a mistake).
    pub fn kind<K: crate::registry::Kind>(&self, c: &mut Check, key: &str, required: bool) -> Option<K> {
        if !self.has(key) {
            if required {
                c.push(&self.at(key), "nothing", format!("{} (required)", K::allowed()));
            }
            return None;
        }
        self.choice(c, key, &K::names()).and_then(|name| K::from_name(&name))
    }

    /// Checks the fields of a section against its `kind`: each of the kind's required fields is
    /// present, and no field of `fields` (the section's kind-dependent fields) is present that the
    /// kind does not use. `key` is the kind's own field (`"kind"`, `"leakage"`).
    pub fn kind_fields<K: crate::registry::Kind>(&self, c: &mut Check, key: &str, kind: K, fields: &[&str]) {
        for field in kind.required() {
            if !self.has(field) {
                c.push(&self.at(field), "nothing", format!("a value (required by {key} = \"{}\")", kind.name()));
            }
        }
        let uses: Vec<&str> = kind.required().iter().chain(kind.optional()).copied().collect();
        for field in fields {
            if self.has(field) && !uses.contains(field) {
                let given = self.get(field).map_or_else(|| "a value".to_string(), show);
                let list = if uses.is_empty() { "no field".to_string() } else { uses.join(", ") };
                c.push(&self.at(field), given, format!("nothing: {key} = \"{}\" uses {list} ({})", kind.name(), kind.summary()));
            }
        }
    }

    /// A list of numbers obeying `rule`, if present.
    pub fn numbers(&self, c: &mut Check, key: &str, rule: Rule) -> Option<Vec<f64>> {
        let v = self.get(key)?;
        let path = self.at(key);
        read_numbers(c, &path, v, rule)
    }

    /// A list of strings, if present.
    pub fn strings(&self, c: &mut Check, key: &str) -> Option<Vec<String>> {
        let v = self.get(key)?;
        match v {
            toml::Value::Array(a) if a.iter().all(|x| x.is_str()) => Some(a.iter().filter_map(|x| x.as_str().map(String::from)).collect()),
            _ => {
                c.push(&self.at(key), show(v), "a list of strings");
                None
            }
        }
    }

    /// One number or a list of numbers obeying `rule`, if present.
    pub fn per_joint(&self, c: &mut Check, key: &str, rule: Rule) -> Option<PerJoint> {
        let v = self.get(key)?;
        if let Some(x) = number_of(v) {
            if rule.ok(x) {
                return Some(PerJoint::One(x));
            }
            c.push(&self.at(key), show(v), format!("{} or a list of them", rule.text()));
            return None;
        }
        let path = self.at(key);
        if !v.is_array() {
            c.push(&path, show(v), format!("{} or a list of them", rule.text()));
            return None;
        }
        read_numbers(c, &path, v, rule).map(PerJoint::Each)
    }

    /// A matrix (a list of rows of numbers, all rows of one length), if present.
    pub fn matrix(&self, c: &mut Check, key: &str, rule: Rule) -> Option<Vec<Vec<f64>>> {
        let v = self.get(key)?;
        let path = self.at(key);
        read_matrix(c, &path, v, rule)
    }

    /// A gain: a number, a list (diagonal) or a matrix, entries > 0 (diagonals) / finite (matrix).
    pub fn gain(&self, c: &mut Check, key: &str) -> Option<GainSpec> {
        let v = self.get(key)?;
        let path = self.at(key);
        if let Some(x) = number_of(v) {
            if Rule::Positive.ok(x) {
                return Some(GainSpec::Scalar(x));
            }
            c.push(&path, show(v), "a number > 0, a list of them (diagonal) or a symmetric positive definite matrix");
            return None;
        }
        match v {
            toml::Value::Array(a) if a.first().is_some_and(|x| x.is_array()) => read_matrix(c, &path, v, Rule::Finite).map(GainSpec::Full),
            toml::Value::Array(_) => read_numbers(c, &path, v, Rule::Positive).map(GainSpec::Diagonal),
            _ => {
                c.push(&path, show(v), "a number > 0, a list of them (diagonal) or a symmetric positive definite matrix");
                None
            }
        }
    }

    /// A sub-table, if present.
    pub fn table(&self, c: &mut Check, key: &str) -> Option<&'a toml::Table> {
        let v = self.get(key)?;
        match v {
            toml::Value::Table(t) => Some(t),
            _ => {
                c.push(&self.at(key), show(v), "a table");
                None
            }
        }
    }
}

fn read_numbers(c: &mut Check, path: &str, v: &toml::Value, rule: Rule) -> Option<Vec<f64>> {
    let toml::Value::Array(a) = v else {
        c.push(path, show(v), format!("a list of numbers, each {}", rule.text()));
        return None;
    };
    let mut out = Vec::with_capacity(a.len());
    let mut ok = true;
    for (i, x) in a.iter().enumerate() {
        match number_of(x) {
            Some(y) if rule.ok(y) => out.push(y),
            _ => {
                c.push(&format!("{path}[{i}]"), show(x), rule.text());
                ok = false;
            }
        }
    }
    ok.then_some(out)
}

fn read_matrix(c: &mut Check, path: &str, v: &toml::Value, rule: Rule) -> Option<Vec<Vec<f64>>> {
    let toml::Value::Array(rows) = v else {
        c.push(path, show(v), "a list of rows, each a list of numbers");
        return None;
    };
    let mut out = Vec::with_capacity(rows.len());
    let mut ok = true;
    for (i, r) in rows.iter().enumerate() {
        match read_numbers(c, &format!("{path}[{i}]"), r, rule) {
            Some(row) => out.push(row),
            None => ok = false,
        }
    }
    if ok {
        if let Some(first) = out.first() {
            let w = first.len();
            if let Some((i, r)) = out.iter().enumerate().find(|(_, r)| r.len() != w) {
                c.push(&format!("{path}[{i}]"), format!("a row of {} numbers", r.len()), format!("{w} numbers, like row 0"));
                ok = false;
            }
        }
    }
    ok.then_some(out)
}
