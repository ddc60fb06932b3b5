//! Writers: response maps as Parquet (ZSTD, spec and version in the file metadata) and time
//! histories as Parquet or CSV. Every file is written to a hidden temporary name in its
//! destination folder and renamed into place, so readers never see a partial file.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use parquet::basic::{Compression, ZstdLevel};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;
use parquet::schema::types::ColumnPath;

use super::staged::Staged;
use crate::error::{Error, Result, Source};

/// One column's values for a row group.
#[derive(Clone, Debug)]
pub enum ColData {
    U64(Vec<u64>),
    I64(Vec<Option<i64>>),
    F64(Vec<Option<f64>>),
    Str(Vec<Option<String>>),
    Bool(Vec<Option<bool>>),
    /// A list of doubles per row (Parquet LIST; an empty list for a failed row).
    ListF64(Vec<Vec<f64>>),
}

/// Column name, whether nulls are allowed, and values.
#[derive(Clone, Debug)]
pub struct Column {
    pub name: String,
    pub nullable: bool,
    pub data: ColData,
}

impl Column {
    pub fn new(name: &str, nullable: bool, data: ColData) -> Column {
        Column {
            name: name.to_string(),
            nullable,
            data,
        }
    }

    fn schema_line(&self) -> String {
        let rep = if self.nullable {
            "optional"
        } else {
            "required"
        };
        let ty = match self.data {
            ColData::U64(_) => "int64 {} (INTEGER(64,false))",
            ColData::I64(_) => "int64 {}",
            ColData::F64(_) => "double {}",
            ColData::Str(_) => "binary {} (STRING)",
            ColData::Bool(_) => "boolean {}",
            ColData::ListF64(_) => {
                return format!(
                    "  required group {} (LIST) {{ repeated group list {{ required double element; }} }}",
                    self.name
                )
            }
        };
        format!("  {rep} {};", ty.replace("{}", &self.name))
    }
}

fn pq(path: &Path, e: impl Into<Source>) -> Error {
    Error::file_because(path, "cannot write Parquet", e)
}

/// A Parquet file being written row group by row group.
pub struct ParquetOut {
    writer: SerializedFileWriter<File>,
    staged: Staged,
    /// The column names, in schema order, and the footer's key-value pairs.
    names: Vec<String>,
    meta: Vec<(String, String)>,
    /// The digest of the rows written so far ([`Digest`]), kept when asked for.
    digest: Option<Digest>,
}

/// A SHA-256 digest of a file's rows, independent of how they are cut into row groups: one
/// hash per column over its values in row order (nulls and list lengths included, numbers
/// by their bits), then one over the footer's key-value pairs and the columns' names and
/// hashes. Written into a chunk's footer as `respmap.digest` and recomputed from the decoded
/// file, it tells a chunk whose pages or metadata were damaged but still decode from a whole
/// one.
#[derive(Clone)]
pub struct Digest {
    columns: Vec<(String, sha2::Sha256)>,
    /// The footer's key-value pairs (but the digest's own), sorted by key.
    meta: BTreeMap<String, String>,
}

impl Digest {
    /// The digest of no rows of the columns `names` in a file with footer pairs `meta`.
    pub fn new<'a>(
        names: impl IntoIterator<Item = &'a str>,
        meta: impl IntoIterator<Item = (String, String)>,
    ) -> Digest {
        use sha2::Digest as _;
        Digest {
            columns: names
                .into_iter()
                .map(|n| (n.to_string(), sha2::Sha256::new()))
                .collect(),
            meta: meta
                .into_iter()
                .filter(|(k, _)| k != "respmap.digest")
                .collect(),
        }
    }

    pub fn add(&mut self, cols: &[Column]) {
        use sha2::Digest as _;
        for ((_, h), c) in self.columns.iter_mut().zip(cols) {
            let opt = |h: &mut sha2::Sha256, bits: Option<u64>| match bits {
                Some(b) => {
                    h.update([1]);
                    h.update(b.to_le_bytes());
                }
                None => h.update([0]),
            };
            match &c.data {
                ColData::U64(v) => v.iter().for_each(|x| opt(h, Some(*x))),
                ColData::I64(v) => v.iter().for_each(|x| opt(h, x.map(|x| x as u64))),
                ColData::Bool(v) => v.iter().for_each(|x| opt(h, x.map(u64::from))),
                ColData::F64(v) => v.iter().for_each(|x| opt(h, x.map(f64::to_bits))),
                ColData::Str(v) => v.iter().for_each(|x| match x {
                    Some(s) => {
                        opt(h, Some(s.len() as u64));
                        h.update(s.as_bytes());
                    }
                    None => opt(h, None),
                }),
                ColData::ListF64(v) => v.iter().for_each(|row| {
                    opt(h, Some(row.len() as u64));
                    row.iter().for_each(|x| h.update(x.to_bits().to_le_bytes()));
                }),
            }
        }
    }

    /// The digest as hex.
    pub fn hex(&self) -> String {
        use sha2::Digest as _;
        let mut all = sha2::Sha256::new();
        for (k, v) in &self.meta {
            all.update((k.len() as u64).to_le_bytes());
            all.update(k.as_bytes());
            all.update((v.len() as u64).to_le_bytes());
            all.update(v.as_bytes());
        }
        for (name, h) in &self.columns {
            all.update(name.as_bytes());
            all.update([0]);
            all.update(h.clone().finalize());
        }
        all.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// The metadata key pandas reads its column types from.
pub const PANDAS_KEY: &str = "pandas";

/// pandas' own metadata naming the integer columns that may hold nulls (the counts, and the
/// seed and realisations of random-road maps) as its nullable `Int64`, so that
/// `pd.read_parquet` keeps them integers with or without a failed row; every other column
/// keeps the type pandas gives its Arrow type. None where the file has no such column.
/// Polars, DuckDB and pyarrow read the Parquet types and ignore this key.
fn pandas_metadata(cols: &[Column]) -> Option<String> {
    let ints: Vec<String> = cols
        .iter()
        .filter(|c| matches!(c.data, ColData::I64(_)))
        .map(|c| {
            let name = c.name.replace('\\', "\\\\").replace('"', "\\\"");
            format!(
                r#"{{"name": "{name}", "field_name": "{name}", "pandas_type": "int64", "numpy_type": "Int64", "metadata": null}}"#
            )
        })
        .collect();
    (!ints.is_empty()).then(|| {
        format!(
            r#"{{"index_columns": [], "column_indexes": [], "columns": [{}], "creator": {{"library": "respmap", "version": "{}"}}, "pandas_version": "2.0.0"}}"#,
            ints.join(", "),
            env!("CARGO_PKG_VERSION")
        )
    })
}

impl ParquetOut {
    /// `schema_of` gives the column layout (values are ignored); `meta` the key-value pairs.
    pub fn create(
        dest: &Path,
        schema_of: &[Column],
        meta: &[(&str, String)],
    ) -> Result<ParquetOut> {
        let (staged, file) = Staged::create(dest)?;
        let lines: Vec<String> = schema_of.iter().map(Column::schema_line).collect();
        let msg = format!("message respmap {{\n{}\n}}", lines.join("\n"));
        let schema = Arc::new(
            parse_message_type(&msg).map_err(|e| Error::Internal(format!("schema: {e}")))?,
        );
        // Every footer pair, pandas' own among them (a chunk's digest covers them all).
        let mut meta: Vec<(String, String)> = meta
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        if let Some(p) = pandas_metadata(schema_of) {
            meta.push((PANDAS_KEY.to_string(), p));
        }
        let kv: Vec<KeyValue> = meta
            .iter()
            .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
            .collect();
        // Dictionary encoding only for the text columns: numeric columns are mostly distinct
        // values, for which building a dictionary and then falling back costs time and
        // gains nothing that ZSTD does not.
        let mut props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(
                ZstdLevel::try_new(1).expect("valid level"),
            ))
            .set_dictionary_enabled(false)
            .set_created_by(format!("respmap {}", env!("CARGO_PKG_VERSION")))
            .set_key_value_metadata(Some(kv));
        for c in schema_of {
            if matches!(c.data, ColData::Str(_)) {
                props =
                    props.set_column_dictionary_enabled(ColumnPath::from(c.name.as_str()), true);
            }
        }
        let props = props.build();
        let writer =
            SerializedFileWriter::new(file, schema, Arc::new(props)).map_err(|e| pq(dest, e))?;
        Ok(ParquetOut {
            writer,
            staged,
            names: schema_of.iter().map(|c| c.name.clone()).collect(),
            meta,
            digest: None,
        })
    }

    /// Keeps a digest of the rows and writes it into the footer as `respmap.digest`.
    pub fn with_digest(mut self) -> ParquetOut {
        self.digest = Some(Digest::new(
            self.names.iter().map(String::as_str),
            self.meta.iter().cloned(),
        ));
        self
    }

    pub fn write_group(&mut self, cols: &[Column]) -> Result<()> {
        if let Some(d) = &mut self.digest {
            d.add(cols);
        }
        let dest = self.staged.dest.clone();
        let mut rg = self.writer.next_row_group().map_err(|e| pq(&dest, e))?;
        for c in cols {
            let mut cw = rg
                .next_column()
                .map_err(|e| pq(&dest, e))?
                .ok_or_else(|| Error::Internal("more columns than the schema".into()))?;
            fn defs<T>(v: &[Option<T>]) -> Vec<i16> {
                v.iter().map(|x| i16::from(x.is_some())).collect()
            }
            let res = match &c.data {
                ColData::U64(v) => {
                    let vals: Vec<i64> = v.iter().map(|&x| x as i64).collect();
                    cw.typed::<Int64Type>().write_batch(&vals, None, None)
                }
                ColData::I64(v) => {
                    let vals: Vec<i64> = v.iter().flatten().copied().collect();
                    let d = defs(v);
                    cw.typed::<Int64Type>().write_batch(&vals, Some(&d), None)
                }
                ColData::Bool(v) => {
                    let vals: Vec<bool> = v.iter().flatten().copied().collect();
                    if c.nullable {
                        let d = defs(v);
                        cw.typed::<BoolType>().write_batch(&vals, Some(&d), None)
                    } else {
                        cw.typed::<BoolType>().write_batch(&vals, None, None)
                    }
                }
                ColData::F64(v) => {
                    let vals: Vec<f64> = v.iter().flatten().copied().collect();
                    if c.nullable {
                        let d = defs(v);
                        cw.typed::<DoubleType>().write_batch(&vals, Some(&d), None)
                    } else {
                        cw.typed::<DoubleType>().write_batch(&vals, None, None)
                    }
                }
                ColData::Str(v) => {
                    // A run of one text (a map's layout, law, sensor) shares one buffer.
                    let mut vals: Vec<ByteArray> = Vec::with_capacity(v.len());
                    let mut last: Option<(&str, ByteArray)> = None;
                    for s in v.iter().flatten() {
                        match &last {
                            Some((t, b)) if *t == s.as_str() => vals.push(b.clone()),
                            _ => {
                                let b = ByteArray::from(s.as_str());
                                vals.push(b.clone());
                                last = Some((s.as_str(), b));
                            }
                        }
                    }
                    if c.nullable {
                        let d = defs(v);
                        cw.typed::<ByteArrayType>()
                            .write_batch(&vals, Some(&d), None)
                    } else {
                        cw.typed::<ByteArrayType>().write_batch(&vals, None, None)
                    }
                }
                ColData::ListF64(v) => {
                    // Definition level 1 for an element, 0 for an empty list; repetition
                    // level 0 starts a row.
                    let vals: Vec<f64> = v.iter().flatten().copied().collect();
                    let (mut d, mut r) = (vec![], vec![]);
                    for row in v {
                        if row.is_empty() {
                            d.push(0);
                            r.push(0);
                        }
                        for k in 0..row.len() {
                            d.push(1);
                            r.push(i16::from(k > 0));
                        }
                    }
                    cw.typed::<DoubleType>()
                        .write_batch(&vals, Some(&d), Some(&r))
                }
            };
            res.map_err(|e| pq(&dest, e))?;
            cw.close().map_err(|e| pq(&dest, e))?;
        }
        rg.close().map_err(|e| pq(&dest, e))?;
        Ok(())
    }

    /// Where the file goes when finished.
    pub fn dest(&self) -> &Path {
        &self.staged.dest
    }

    pub fn finish(self) -> Result<()> {
        self.close()?.commit()
    }

    /// Writes the footer and closes the file, still under its temporary name.
    pub fn close(mut self) -> Result<Staged> {
        let dest = self.staged.dest.clone();
        if let Some(d) = &self.digest {
            self.writer
                .append_key_value_metadata(KeyValue::new("respmap.digest".into(), d.hex()));
        }
        self.writer.close().map_err(|e| pq(&dest, e))?;
        Ok(self.staged)
    }
}

/// A respmap Parquet file read back: its columns (whole file) and key-value metadata.
pub struct ParquetIn {
    pub columns: Vec<Column>,
    pub meta: BTreeMap<String, String>,
    /// Rows of each row group, in order.
    pub groups: Vec<u64>,
}

fn rd(path: &Path, e: impl Into<Source>) -> Error {
    let e: Source = e.into();
    if e.to_string().contains("Disabled feature at compile time") {
        return Error::file_because(
            path,
            "is compressed with a codec respmap does not read (it reads ZSTD, which it writes, and Snappy, the default of pandas and Polars); rewrite it with one of those",
            e,
        );
    }
    Error::file_because(path, "cannot read Parquet", e)
}

/// Whether a decoded file's rows and footer match the digest in its footer: None if it has
/// none.
pub fn digest_matches(t: &ParquetIn) -> Option<bool> {
    let want = t.meta.get("respmap.digest")?;
    let mut d = Digest::new(t.columns.iter().map(|c| c.name.as_str()), t.meta.clone());
    d.add(&t.columns);
    Some(d.hex() == *want)
}

/// The same for the file at `path`, whose footer pairs `meta` the caller has read: None if it
/// has no digest, Some(false) if it does not decode or does not match (a damaged file).
pub fn digest_holds(path: &Path, meta: &BTreeMap<String, String>) -> Option<bool> {
    meta.get("respmap.digest")?;
    Some(read_parquet(path).is_ok_and(|t| digest_matches(&t) == Some(true)))
}

thread_local! {
    /// Whether this thread is decoding a file under [`guarded`] (its panics are reported as
    /// a damaged file, not printed).
    static DECODING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `read` on the file at `path` so that a panic of the Parquet decoder (a damaged page
/// can reach one: a bit flipped in a dictionary page's header) is the error "damaged",
/// naming the file, instead of a crash: the reader's checks cannot all run before decoding,
/// and a chunk's digest is of its decoded rows. The panic hook stays silent for it.
fn guarded<T>(path: &Path, read: impl FnOnce() -> Result<T>) -> Result<T> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let prev = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !DECODING.with(|d| d.get()) {
                prev(info)
            }
        }));
    });
    let was = DECODING.with(|d| d.replace(true));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(read));
    DECODING.with(|d| d.set(was));
    r.unwrap_or_else(|p| {
        let why = p
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| p.downcast_ref::<&str>().copied())
            .unwrap_or("the decoder stopped");
        Err(Error::file(
            path,
            format!("is damaged: its pages do not decode ({why}); remove it, or rerun its spec (a chunked run recomputes it)"),
        ))
    })
}

/// The key-value metadata and the row count of a Parquet file, from its footer alone.
pub fn read_footer(path: &Path) -> Result<(BTreeMap<String, String>, u64)> {
    guarded(path, || read_footer_unguarded(path))
}

fn read_footer_unguarded(path: &Path) -> Result<(BTreeMap<String, String>, u64)> {
    let file = File::open(path).map_err(|e| Error::file_because(path, "cannot open", e))?;
    let reader = SerializedFileReader::new(file).map_err(|e| rd(path, e))?;
    let fm = reader.metadata().file_metadata();
    Ok((key_values(fm.key_value_metadata()), fm.num_rows() as u64))
}

fn key_values(kv: Option<&Vec<KeyValue>>) -> BTreeMap<String, String> {
    kv.into_iter()
        .flatten()
        .filter_map(|k| k.value.clone().map(|v| (k.key.clone(), v)))
        .collect()
}

/// Reads a whole Parquet file of the column kinds respmap writes (uint64, int64, double,
/// string, list of double). Any other column type is an error naming the column.
pub fn read_parquet(path: &Path) -> Result<ParquetIn> {
    guarded(path, || read_parquet_unguarded(path))
}

fn read_parquet_unguarded(path: &Path) -> Result<ParquetIn> {
    use parquet::basic::{LogicalType, Type as Physical};
    use parquet::column::reader::get_typed_column_reader;
    let file = File::open(path).map_err(|e| Error::file_because(path, "cannot open", e))?;
    let reader = SerializedFileReader::new(file).map_err(|e| rd(path, e))?;
    let md = reader.metadata();
    let schema = md.file_metadata().schema_descr();
    let mut columns = vec![];
    for i in 0..schema.num_columns() {
        let d = schema.column(i);
        let name = d.path().parts()[0].clone();
        let nullable = d.max_def_level() > 0 && d.max_rep_level() == 0;
        let data = match (d.physical_type(), d.max_rep_level(), d.logical_type_ref()) {
            (Physical::DOUBLE, 1, _) => ColData::ListF64(vec![]),
            (_, r, _) if r > 0 => {
                return Err(rd(
                    path,
                    format!(
                    "column {name}: nested columns other than a list of doubles are not respmap's"
                ),
                ))
            }
            (Physical::INT64, _, Some(LogicalType::Integer(t))) if !t.is_signed => {
                ColData::U64(vec![])
            }
            (Physical::INT64, _, _) => ColData::I64(vec![]),
            (Physical::DOUBLE, _, _) => ColData::F64(vec![]),
            (Physical::BYTE_ARRAY, _, _) => ColData::Str(vec![]),
            (Physical::BOOLEAN, _, _) => ColData::Bool(vec![]),
            (t, _, _) => {
                return Err(rd(
                    path,
                    format!("column {name}: type {t} is not one respmap writes"),
                ))
            }
        };
        columns.push(Column::new(&name, nullable, data));
    }
    let mut groups = vec![];
    for g in 0..md.num_row_groups() {
        let rg = reader.get_row_group(g).map_err(|e| rd(path, e))?;
        groups.push(rg.metadata().num_rows() as u64);
        for (i, col) in columns.iter_mut().enumerate() {
            let cr = rg.get_column_reader(i).map_err(|e| rd(path, e))?;
            let (mut def, mut rep) = (vec![], vec![]);
            // Present values come out packed; definition levels say which rows they fill.
            macro_rules! read_all {
                ($ty:ty) => {{
                    let mut r = get_typed_column_reader::<$ty>(cr);
                    let mut vals = vec![];
                    loop {
                        let (n, _, _) = r
                            .read_records(usize::MAX, Some(&mut def), Some(&mut rep), &mut vals)
                            .map_err(|e| rd(path, e))?;
                        if n == 0 {
                            break;
                        }
                    }
                    vals
                }};
            }
            fn spread<T>(vals: Vec<T>, def: &[i16], nullable: bool) -> Vec<Option<T>> {
                if !nullable {
                    return vals.into_iter().map(Some).collect();
                }
                let mut it = vals.into_iter();
                def.iter()
                    .map(|&d| if d > 0 { it.next() } else { None })
                    .collect()
            }
            let nullable = col.nullable;
            match &mut col.data {
                ColData::U64(v) => v.extend(read_all!(Int64Type).into_iter().map(|x| x as u64)),
                ColData::I64(v) => v.extend(spread(read_all!(Int64Type), &def, nullable)),
                ColData::F64(v) => v.extend(spread(read_all!(DoubleType), &def, nullable)),
                ColData::Bool(v) => v.extend(spread(read_all!(BoolType), &def, nullable)),
                ColData::Str(v) => {
                    let vals = read_all!(ByteArrayType)
                        .into_iter()
                        .map(|b| String::from_utf8_lossy(b.data()).into_owned())
                        .collect();
                    v.extend(spread(vals, &def, nullable))
                }
                ColData::ListF64(v) => {
                    let mut it = read_all!(DoubleType).into_iter();
                    for (&d, &r) in def.iter().zip(&rep) {
                        if r == 0 {
                            v.push(vec![]);
                        }
                        if d > 0 {
                            let row = v.last_mut().expect("a row starts at repetition 0");
                            row.extend(it.next());
                        }
                    }
                }
            }
        }
    }
    Ok(ParquetIn {
        columns,
        meta: key_values(md.file_metadata().key_value_metadata()),
        groups,
    })
}

impl ColData {
    pub fn len(&self) -> usize {
        match self {
            ColData::U64(v) => v.len(),
            ColData::I64(v) => v.len(),
            ColData::F64(v) => v.len(),
            ColData::Str(v) => v.len(),
            ColData::Bool(v) => v.len(),
            ColData::ListF64(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Rows `range` of this column.
    pub fn slice(&self, range: std::ops::Range<usize>) -> ColData {
        match self {
            ColData::U64(v) => ColData::U64(v[range].to_vec()),
            ColData::I64(v) => ColData::I64(v[range].to_vec()),
            ColData::F64(v) => ColData::F64(v[range].to_vec()),
            ColData::Str(v) => ColData::Str(v[range].to_vec()),
            ColData::Bool(v) => ColData::Bool(v[range].to_vec()),
            ColData::ListF64(v) => ColData::ListF64(v[range].to_vec()),
        }
    }

    /// The rows `rows` of this column, in that order.
    pub fn take(&self, rows: &[usize]) -> ColData {
        fn pick<T: Clone>(v: &[T], rows: &[usize]) -> Vec<T> {
            rows.iter().map(|&r| v[r].clone()).collect()
        }
        match self {
            ColData::U64(v) => ColData::U64(pick(v, rows)),
            ColData::I64(v) => ColData::I64(pick(v, rows)),
            ColData::F64(v) => ColData::F64(pick(v, rows)),
            ColData::Str(v) => ColData::Str(pick(v, rows)),
            ColData::Bool(v) => ColData::Bool(pick(v, rows)),
            ColData::ListF64(v) => ColData::ListF64(pick(v, rows)),
        }
    }

    /// Appends `other`, which must be the same kind of column.
    pub fn append(&mut self, other: ColData) -> bool {
        match (self, other) {
            (ColData::U64(a), ColData::U64(b)) => a.extend(b),
            (ColData::I64(a), ColData::I64(b)) => a.extend(b),
            (ColData::F64(a), ColData::F64(b)) => a.extend(b),
            (ColData::Str(a), ColData::Str(b)) => a.extend(b),
            (ColData::Bool(a), ColData::Bool(b)) => a.extend(b),
            (ColData::ListF64(a), ColData::ListF64(b)) => a.extend(b),
            _ => return false,
        }
        true
    }
}

/// Writes named f64 columns as CSV (header line, then rows; shortest round-trip formatting).
pub fn write_csv(dest: &Path, cols: &[(&str, Vec<f64>)]) -> Result<()> {
    use std::io::Write;
    let (staged, file) = Staged::create(dest)?;
    let mut w = std::io::BufWriter::new(file);
    let io = |e: std::io::Error| Error::file_because(dest, "cannot write CSV", e);
    csv_rows(&mut w, cols).map_err(io)?;
    w.flush().map_err(io)?;
    drop(w);
    staged.commit()
}

/// The CSV text of `cols` (a header, then one line per row) into `w`.
pub fn csv_rows(w: &mut impl std::io::Write, cols: &[(&str, Vec<f64>)]) -> std::io::Result<()> {
    let names: Vec<&str> = cols.iter().map(|c| c.0).collect();
    writeln!(w, "{}", names.join(","))?;
    let rows = cols.first().map(|c| c.1.len()).unwrap_or(0);
    for r in 0..rows {
        let line: Vec<String> = cols.iter().map(|c| csv_number(c.1[r])).collect();
        writeln!(w, "{}", line.join(","))?;
    }
    Ok(())
}

/// A number as CSV text: the shortest digits that read back to the same f64, in scientific
/// notation where plain decimals would need a run of zeros (|x| < 1e-4 or ≥ 1e16).
pub fn csv_number(x: f64) -> String {
    let a = x.abs();
    if x != 0.0 && x.is_finite() && !(1e-4..1e16).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}
