//! A sweep's rows in and out of an archive ([`crate::archive`] is the file): everything stored
//! for it — its definition, trials, every episode row, summary points, builds, replays and
//! policies, and the latest checkpoint of each unfinished trial — read in one snapshot, and
//! written back on another coordinator as a new sweep.
//!
//! Rows travel column by column as SQLite holds them, so a column a later migration adds
//! travels without code here; which columns are ids, and how they are given anew, is
//! [`remap`]'s. An import takes new ids for the sweep and its trials (as creating a sweep
//! does, never an id a deleted sweep had); ids of trials outside the archive (where a trial
//! started from another sweep's) are kept as provenance, their curricula resolved at export.
//! Trials that were running are queued again: the archive holds no leases, and each resumes
//! from its checkpoint.
//!
//! An import is checked whole ([`check_archive`]) before the store takes its writer's turn,
//! then written in one transaction: a bad archive stores nothing.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;

use serde_json::Value;
use sqlx::sqlite::SqliteRow;
use sqlx::{Column, Row, TypeInfo, ValueRef};
use tokio::sync::mpsc;

use super::sweeps::next_id_query;
use super::{Store, StoreError, StoreResult, SweepId, TrialId};
use crate::archive::{self, ArchiveError, Block, Header, Reader};
use crate::model::TrialState;

/// The tables a sweep is made of, in the order an archive holds them (a row's references come
/// before it).
pub const TABLES: [&str; 7] = ["sweeps", "trials", "episodes", "trial_points", "trial_builds", "replays", "checkpoints"];

/// Rows inserted per statement (SQLite allows 32,766 bound values in one).
const MAX_BOUND_VALUES: usize = 30_000;

/// What an export sends, in order: the header, then blocks.
#[derive(Debug)]
pub enum Piece {
    Header(Header),
    Block(Block),
}

/// A column as this database declares it.
#[derive(Debug, Clone)]
pub struct ColumnInfo {
    pub name: String,
    /// INTEGER, REAL, TEXT or BLOB.
    pub kind: String,
    pub not_null: bool,
    pub has_default: bool,
}

/// This database's schema: its latest migration and the archived tables' columns.
#[derive(Debug, Clone)]
pub struct Schema {
    pub version: i64,
    pub tables: BTreeMap<String, Vec<ColumnInfo>>,
}

/// What [`check_archive`] found in a whole, valid archive.
#[derive(Debug, Clone)]
pub struct Plan {
    pub header: Header,
    /// The archive's trial ids, ascending.
    pub trials: Vec<i64>,
    /// Rows per table.
    pub rows: BTreeMap<String, u64>,
    /// Trials not done, failed or cancelled: they will run on this coordinator.
    pub unfinished: u64,
}

/// What an import stored.
#[derive(Debug, Clone)]
pub struct Imported {
    pub sweep_id: SweepId,
    /// (id in the archive, id here), ascending.
    pub trials: Vec<(i64, TrialId)>,
    pub rows: BTreeMap<String, u64>,
    /// Trials that were running when exported, queued again.
    pub requeued: u64,
}

impl Store {
    /// The schema archives are checked against.
    pub async fn archive_schema(&self) -> StoreResult<Schema> {
        let version: i64 = sqlx::query_scalar("SELECT COALESCE(MAX(version), 0) FROM _sqlx_migrations WHERE success").fetch_one(&self.reads).await?;
        let mut tables = BTreeMap::new();
        for table in TABLES {
            let cols: Vec<(i64, String, String, i64, Option<String>, i64)> =
                sqlx::query_as(&format!("PRAGMA table_info({table})")).fetch_all(&self.reads).await?;
            let cols = cols
                .into_iter()
                .map(|(_, name, kind, not_null, default, _)| ColumnInfo {
                    name,
                    kind: kind.to_uppercase(),
                    not_null: not_null != 0,
                    has_default: default.is_some(),
                })
                .collect();
            tables.insert(table.to_string(), cols);
        }
        Ok(Schema { version, tables })
    }

    /// Sends sweep `id`'s header and rows into `out`, all read in one read transaction (one
    /// snapshot: rows written meanwhile are in it or not, for every trial alike). Stops early,
    /// without error, when `out` is dropped.
    pub async fn export_sweep(&self, id: SweepId, out: mpsc::Sender<Piece>, now: f64) -> StoreResult<()> {
        let schema = self.archive_schema().await?;
        let mut tx = self.reads.begin().await?;
        let sweep = select(&mut tx, "sweeps", "SELECT * FROM sweeps WHERE id = ?", id.0).await?;
        let Some(first) = sweep.rows.first() else {
            return Err(StoreError::NotFound(format!("sweep {id}")));
        };
        let name = column(&sweep, first, "name").and_then(Value::as_str).unwrap_or_default().to_string();
        let header = Header {
            archive: archive::KIND.into(),
            format: archive::FORMAT,
            schema: schema.version,
            coordinator: env!("CARGO_PKG_VERSION").into(),
            exported_at: now,
            sweep_id: id.0,
            name,
        };
        let trials = select(&mut tx, "trials", "SELECT * FROM trials WHERE sweep_id = ? ORDER BY id", id.0).await?;
        let mut states = Vec::new();
        for row in &trials.rows {
            let trial = column(&trials, row, "id").and_then(Value::as_i64).ok_or_else(|| StoreError::Corrupt("a trial without an id".into()))?;
            states.push((trial, column(&trials, row, "state").and_then(Value::as_str).unwrap_or_default().to_string()));
        }
        for piece in [Piece::Header(header), Piece::Block(sweep), Piece::Block(trials)] {
            if out.send(piece).await.is_err() {
                return Ok(());
            }
        }
        for (trial, state) in states {
            let mut blocks = vec![
                select(&mut tx, "episodes", "SELECT * FROM episodes WHERE trial_id = ? ORDER BY episode", trial).await?,
                select(&mut tx, "trial_points", "SELECT * FROM trial_points WHERE trial_id = ? ORDER BY episode", trial).await?,
                select(&mut tx, "trial_builds", "SELECT * FROM trial_builds WHERE trial_id = ? ORDER BY first_episode, build", trial).await?,
            ];
            // One replay (with its policy) per line: a line stays a few megabytes at most.
            let replays = select(&mut tx, "replays", "SELECT * FROM replays WHERE trial_id = ? ORDER BY episode", trial).await?;
            blocks.extend(replays.rows.into_iter().map(|row| Block {
                table: replays.table.clone(),
                columns: replays.columns.clone(),
                rows: vec![row],
            }));
            if state != TrialState::Done.as_str() {
                let mut checkpoint = select(&mut tx, "checkpoints", "SELECT * FROM checkpoints WHERE trial_id = ?", trial).await?;
                resolve_fork_curriculum(&mut tx, &mut checkpoint).await?;
                blocks.push(checkpoint);
            }
            for block in blocks.into_iter().filter(|b| !b.rows.is_empty()) {
                if out.send(Piece::Block(block)).await.is_err() {
                    return Ok(());
                }
            }
        }
        tx.rollback().await?;
        Ok(())
    }

    /// Stores the archive at `path` (checked whole by [`check_archive`] into `plan`) as a new
    /// sweep, in one transaction.
    pub async fn import_sweep(&self, path: &Path, plan: &Plan, schema: &Schema) -> StoreResult<Imported> {
        let mut tx = self.begin_immediate().await?;
        // A fork's parent and its branches arrive in one block, in id order; checked at commit.
        sqlx::query("PRAGMA defer_foreign_keys = ON").execute(&mut *tx).await?;
        let sweep_id: i64 = sqlx::query_scalar(&next_id_query("sweeps")).fetch_one(&mut *tx).await?;
        let first_trial: i64 = sqlx::query_scalar(&next_id_query("trials")).fetch_one(&mut *tx).await?;
        let ids = Ids { sweep: sweep_id, trials: plan.trials.iter().enumerate().map(|(i, &old)| (old, first_trial + i as i64)).collect() };
        let (blocks_tx, mut blocks) = mpsc::channel::<Block>(4);
        let file = path.to_path_buf();
        let schema_version = schema.version;
        let reader = tokio::task::spawn_blocking(move || -> Result<(), ArchiveError> {
            let (mut r, header) = Reader::new(std::fs::File::open(&file)?)?;
            if header.schema > schema_version {
                return Err(ArchiveError::Invalid("its schema changed between its check and its import".into()));
            }
            while let Some(block) = r.next_block()? {
                if blocks_tx.blocking_send(block).is_err() {
                    break;
                }
            }
            Ok(())
        });
        let mut requeued = 0;
        while let Some(mut block) = blocks.recv().await {
            for row in &mut block.rows {
                requeued += remap(&block.table, &block.columns, row, &ids)?;
            }
            insert(&mut tx, &block, &schema.tables[&block.table]).await.map_err(refused_row)?;
        }
        match reader.await {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(archive_refused(e)),
            Err(e) => return Err(StoreError::Corrupt(format!("reading the archive: {e}"))),
        }
        tx.commit().await.map_err(refused_row)?;
        let mut trials: Vec<(i64, TrialId)> = ids.trials.into_iter().map(|(old, new)| (old, TrialId(new))).collect();
        trials.sort();
        Ok(Imported { sweep_id: SweepId(sweep_id), trials, rows: plan.rows.clone(), requeued })
    }
}

/// Reads the archive at `path` whole and checks it against `schema` (its format, checksum and
/// counts; every table and column known here, every value of its column's type, every
/// reference to a trial inside it, its definition and specs readable); nothing is stored.
pub fn check_archive(path: &Path, schema: &Schema) -> StoreResult<Plan> {
    check(path, schema).map_err(archive_refused)
}

fn check(path: &Path, schema: &Schema) -> Result<Plan, ArchiveError> {
    let bad = |m: String| ArchiveError::Invalid(m);
    let (mut r, header) = Reader::new(std::fs::File::open(path)?)?;
    if header.schema > schema.version {
        return Err(bad(format!(
            "it was written by a coordinator of database schema {}, newer than this one's ({}): import it with a newer coordinator",
            header.schema, schema.version
        )));
    }
    let mut trials: HashSet<i64> = HashSet::new();
    let mut parents: Vec<i64> = Vec::new();
    let mut rows: BTreeMap<String, u64> = BTreeMap::new();
    let mut unfinished = 0;
    let mut position = 0;
    while let Some(block) = r.next_block()? {
        position += 1;
        let t = block.table.as_str();
        let Some(known) = schema.tables.get(t) else {
            return Err(bad(format!("block {position} is of table {t:?}, which no sweep has (only {})", TABLES.join(", "))));
        };
        if position == 1 && t != "sweeps" {
            return Err(bad("its first block is not its sweep".into()));
        }
        if position > 1 && t == "sweeps" {
            return Err(bad("it holds its sweep more than once".into()));
        }
        if t != "sweeps" && t != "trials" && trials.is_empty() {
            return Err(bad(format!("its {t} come before its trials")));
        }
        let columns = check_columns(&block, known)?;
        for row in &block.rows {
            for (c, v) in columns.iter().zip(row) {
                check_value(t, c, v)?;
            }
            let get = |name: &str| block.columns.iter().position(|c| c == name).map(|i| &row[i]);
            match t {
                "sweeps" => {
                    if block.rows.len() != 1 || get("id").and_then(Value::as_i64) != Some(header.sweep_id) {
                        return Err(bad(format!("its sweep block is not the one row of sweep {}", header.sweep_id)));
                    }
                    let definition = get("definition").and_then(Value::as_str).unwrap_or_default();
                    serde_json::from_str::<experiment::sweep::SweepDef>(definition)
                        .map_err(|e| bad(format!("its sweep's definition cannot be read: {e}")))?;
                }
                "trials" => {
                    let id = get("id").and_then(Value::as_i64).ok_or_else(|| bad("a trial without an id".into()))?;
                    if get("sweep_id").and_then(Value::as_i64) != Some(header.sweep_id) {
                        return Err(bad(format!("trial {id} is not of sweep {}", header.sweep_id)));
                    }
                    if !trials.insert(id) {
                        return Err(bad(format!("it holds trial {id} twice")));
                    }
                    let spec = get("spec").and_then(Value::as_str).unwrap_or_default();
                    serde_json::from_str::<experiment::TrialSpec>(spec).map_err(|e| bad(format!("trial {id}'s spec cannot be read: {e}")))?;
                    let state = get("state").and_then(Value::as_str).unwrap_or_default();
                    if [TrialState::Queued, TrialState::Running].iter().any(|s| s.as_str() == state) {
                        unfinished += 1;
                    }
                    if let Some(parent) = get("fork_parent").and_then(Value::as_i64) {
                        parents.push(parent);
                    }
                }
                _ => {
                    let trial = get("trial_id").and_then(Value::as_i64).unwrap_or(-1);
                    if !trials.contains(&trial) {
                        return Err(bad(format!("a row of its {t} is of trial {trial}, which it does not hold")));
                    }
                    if t == "trial_points" && get("sweep_id").and_then(Value::as_i64) != Some(header.sweep_id) {
                        return Err(bad(format!("a summary point of trial {trial} is not of sweep {}", header.sweep_id)));
                    }
                }
            }
        }
        *rows.entry(t.to_string()).or_default() += block.rows.len() as u64;
    }
    if !rows.contains_key("sweeps") {
        return Err(bad("it holds no sweep".into()));
    }
    if let Some(p) = parents.iter().find(|p| !trials.contains(p)) {
        return Err(bad(format!("a trial forks from trial {p}, which it does not hold")));
    }
    let mut trials: Vec<i64> = trials.into_iter().collect();
    trials.sort_unstable();
    Ok(Plan { header, trials, rows, unfinished })
}

/// The block's columns as this database declares them: each known, none twice, none that must
/// be given missing.
fn check_columns<'a>(block: &Block, known: &'a [ColumnInfo]) -> Result<Vec<&'a ColumnInfo>, ArchiveError> {
    let t = &block.table;
    let mut out = Vec::with_capacity(block.columns.len());
    for name in &block.columns {
        let Some(c) = known.iter().find(|c| &c.name == name) else {
            return Err(ArchiveError::Invalid(format!("its {t} have a column {name:?} this coordinator's {t} do not")));
        };
        if out.iter().any(|o: &&ColumnInfo| o.name == *name) {
            return Err(ArchiveError::Invalid(format!("its {t} name the column {name:?} twice")));
        }
        out.push(c);
    }
    if let Some(missing) = known.iter().find(|c| c.not_null && !c.has_default && !block.columns.contains(&c.name)) {
        return Err(ArchiveError::Invalid(format!("its {t} lack the column {:?}", missing.name)));
    }
    Ok(out)
}

/// A value of the column's declared type (null only where the column allows it).
fn check_value(table: &str, c: &ColumnInfo, v: &Value) -> Result<(), ArchiveError> {
    let fits = match (c.kind.as_str(), v) {
        (_, Value::Null) => !c.not_null,
        ("INTEGER" | "BIGINT", Value::Number(n)) => n.is_i64(),
        ("REAL", Value::Number(_)) => true,
        ("TEXT", Value::String(_)) => true,
        ("BLOB", v) => matches!(archive::blob_bytes(v), Some(Ok(_))),
        _ => false,
    };
    if fits {
        Ok(())
    } else {
        Err(ArchiveError::Invalid(format!("a value of {table}.{} is not {}: {}", c.name, c.kind, short(v))))
    }
}

fn short(v: &Value) -> String {
    let text = v.to_string();
    match text.char_indices().nth(60) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text,
    }
}

/// The new ids: the sweep's, and each archived trial's.
struct Ids {
    sweep: i64,
    trials: HashMap<i64, i64>,
}

/// Gives `row` of `table` its ids on this coordinator (module docs); 1 when it is a trial that
/// was running and is queued again, else 0.
fn remap(table: &str, columns: &[String], row: &mut [Value], ids: &Ids) -> StoreResult<u64> {
    let trial = |v: &Value| v.as_i64().and_then(|old| ids.trials.get(&old)).map(|&new| Value::from(new));
    let running = table == "trials" && columns.iter().zip(row.iter()).any(|(c, v)| c == "state" && v.as_str() == Some(TrialState::Running.as_str()));
    for (c, v) in columns.iter().zip(row.iter_mut()) {
        match (table, c.as_str()) {
            ("sweeps", "id") | ("trials", "sweep_id") | ("trial_points", "sweep_id") => *v = Value::from(ids.sweep),
            ("trials", "id" | "fork_parent") | (_, "trial_id") if !v.is_null() => {
                *v = trial(v).ok_or_else(|| StoreError::Corrupt(format!("{table}.{c} {v} is of no archived trial")))?;
            }
            // Provenance outside the archive is kept as it was.
            ("trials", "started_from") | ("checkpoints", "from_trial") => {
                if let Some(new) = trial(v) {
                    *v = new;
                }
            }
            // No lease of the exporting coordinator exists here.
            ("trials", "lease_id") => *v = Value::Null,
            ("checkpoints", "lease_id") => *v = Value::from(0),
            ("trials", "state") if running => *v = Value::from(TrialState::Queued.as_str()),
            ("trials", "worker" | "slot") if running => *v = Value::Null,
            _ => {}
        }
    }
    Ok(running as u64)
}

/// Inserts the block's rows, many per statement.
async fn insert(conn: &mut sqlx::SqliteConnection, block: &Block, known: &[ColumnInfo]) -> Result<(), sqlx::Error> {
    if block.rows.is_empty() {
        return Ok(());
    }
    // Names checked against the schema already; quoted all the same.
    let columns: Vec<String> = block.columns.iter().map(|c| format!("\"{}\"", c.replace('"', "\"\""))).collect();
    let one = format!("({})", vec!["?"; columns.len()].join(", "));
    let per_statement = (MAX_BOUND_VALUES / columns.len().max(1)).clamp(1, 1000);
    for chunk in block.rows.chunks(per_statement) {
        let sql = format!("INSERT INTO {} ({}) VALUES {}", block.table, columns.join(", "), vec![one.as_str(); chunk.len()].join(", "));
        let mut q = sqlx::query(&sql);
        for row in chunk {
            for (name, v) in block.columns.iter().zip(row) {
                let real = known.iter().any(|c| &c.name == name && c.kind == "REAL");
                q = match v {
                    Value::Null => q.bind(None::<i64>),
                    Value::Number(n) if real => q.bind(n.as_f64()),
                    Value::Number(n) => q.bind(n.as_i64()),
                    Value::String(s) => q.bind(s.clone()),
                    v => q.bind(archive::blob_bytes(v).and_then(Result::ok)),
                };
            }
        }
        q.persistent(false).execute(&mut *conn).await?;
    }
    Ok(())
}

/// A table's rows as `sql` (one `?`, bound to `key`) reads them, every column as stored.
async fn select(conn: &mut sqlx::SqliteConnection, table: &str, sql: &str, key: i64) -> StoreResult<Block> {
    let rows: Vec<SqliteRow> = sqlx::query(sql).bind(key).fetch_all(&mut *conn).await?;
    let columns = rows.first().map(|r| r.columns().iter().map(|c| c.name().to_string()).collect()).unwrap_or_default();
    let rows = rows.iter().map(|r| (0..r.len()).map(|i| value_of(r, i)).collect::<StoreResult<Vec<Value>>>()).collect::<StoreResult<_>>()?;
    Ok(Block { table: table.into(), columns, rows })
}

fn value_of(row: &SqliteRow, i: usize) -> StoreResult<Value> {
    let raw = row.try_get_raw(i)?;
    if raw.is_null() {
        return Ok(Value::Null);
    }
    let kind = raw.type_info().name().to_string();
    Ok(match kind.as_str() {
        "INTEGER" => Value::from(row.try_get::<i64, _>(i)?),
        "REAL" => {
            let x: f64 = row.try_get(i)?;
            serde_json::Number::from_f64(x).map(Value::Number).ok_or_else(|| StoreError::Corrupt(format!("a stored real that is not finite: {x}")))?
        }
        "TEXT" => Value::String(row.try_get(i)?),
        "BLOB" => archive::blob(&row.try_get::<Vec<u8>, _>(i)?),
        other => return Err(StoreError::Corrupt(format!("a stored value of type {other}"))),
    })
}

/// A checkpoint another trial took (a fork's, or a start from another sweep) names that trial's
/// curriculum in the archive itself, so it resumes the same where that trial is not archived.
async fn resolve_fork_curriculum(conn: &mut sqlx::SqliteConnection, block: &mut Block) -> StoreResult<()> {
    let (Some(from), Some(curriculum)) =
        (block.columns.iter().position(|c| c == "from_trial"), block.columns.iter().position(|c| c == "from_curriculum"))
    else {
        return Ok(());
    };
    for row in &mut block.rows {
        if let (Some(trial), true) = (row[from].as_i64(), row[curriculum].is_null()) {
            let name: Option<String> =
                sqlx::query_scalar("SELECT curriculum FROM trials WHERE id = ?").bind(trial).fetch_optional(&mut *conn).await?;
            row[curriculum] = name.map_or(Value::Null, Value::from);
        }
    }
    Ok(())
}

fn column<'a>(block: &Block, row: &'a [Value], name: &str) -> Option<&'a Value> {
    block.columns.iter().position(|c| c == name).map(|i| &row[i])
}

/// A refused archive: a 422 on `archive`, naming why.
fn archive_refused(e: ArchiveError) -> StoreError {
    match e {
        ArchiveError::Invalid(m) => StoreError::field("archive", format!("not imported, nothing stored: {m}")),
        ArchiveError::Io(e) => StoreError::Corrupt(format!("reading the archive: {e}")),
    }
}

/// A row the database refuses (a duplicate key, a state no trial can be in) is the archive's
/// fault, since the rest was checked; any other failure is the database's.
fn refused_row(e: sqlx::Error) -> StoreError {
    match &e {
        sqlx::Error::Database(d) if d.message().contains("constraint") => {
            StoreError::field("archive", format!("not imported, nothing stored: the database refuses a row of it ({})", d.message()))
        }
        _ => StoreError::Database(e),
    }
}
