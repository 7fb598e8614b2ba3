//! The run directory's CSV files: one row type each with its header, a
//! writer that ends every tick on a row boundary, and a reader that names
//! the file, line and column of anything it cannot read.

use crate::run_dir::error::RunDirError;
use crate::RobotStatus;
use std::fmt::Write as _;
use std::fs::File;
use std::io::Write as _;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// One row type of a CSV file of the run directory.
/// A column of a CSV file of the run directory: its name in the header,
/// and what its cells hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    pub name: &'static str,
    pub meaning: &'static str,
}

const fn column(name: &'static str, meaning: &'static str) -> Column {
    Column { name, meaning }
}

pub trait Row: Sized {
    /// The header's columns, in the order rows are written.
    const COLUMNS: &'static [Column];
    /// The columns from this index on were added later: a file written
    /// before them still reads, their cells empty.
    const REQUIRED: usize = Self::COLUMNS.len();
    /// Appends this row as one line, with its end of line.
    fn write_line(&self, out: &mut String);
    /// Reads one row from its cells; the error names the column.
    fn read(cells: &Cells<'_>) -> Result<Self, String>;
}

/// The cells of one line, looked up by column (an index into
/// [`Row::COLUMNS`]) whatever order the file's header has them in.
pub struct Cells<'a> {
    columns: &'static [Column],
    positions: &'a [usize],
    cells: Vec<&'a str>,
}

/// The position of a later column that a file does not have.
const ABSENT: usize = usize::MAX;

impl Cells<'_> {
    fn text(&self, column: usize) -> Result<&str, String> {
        if self.positions[column] == ABSENT {
            return Ok("");
        }
        self.cells
            .get(self.positions[column])
            .copied()
            .ok_or_else(|| {
                format!(
                    "row has {} cells, no `{}` column",
                    self.cells.len(),
                    self.columns[column].name
                )
            })
    }

    /// A number of any kind that parses from the cell.
    pub fn number<T: FromStr>(&self, column: usize) -> Result<T, String> {
        let cell = self.text(column)?;
        cell.parse().map_err(|_| {
            format!(
                "`{}`: cannot read {cell:?} as a number",
                self.columns[column].name
            )
        })
    }

    /// A finite real: NaN or infinity in a record means it is corrupt.
    pub fn real(&self, column: usize) -> Result<f64, String> {
        let v: f64 = self.number(column)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!(
                "`{}`: {v} is not finite",
                self.columns[column].name
            ))
        }
    }

    /// A finite real, or nothing for an empty cell.
    pub fn optional_real(&self, column: usize) -> Result<Option<f64>, String> {
        if self.text(column)?.is_empty() {
            Ok(None)
        } else {
            self.real(column).map(Some)
        }
    }
}

/// Appends `v` as a CSV cell: its shortest exact form, empty if it is not
/// finite.
fn real_cell(out: &mut String, v: f64) {
    if v.is_finite() {
        let _ = write!(out, "{v}");
    }
}

/// `trajectory.csv`: one row per robot per tick, the position at the tick
/// and the objective terms of the plan made at that tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryRow {
    pub tick: u64,
    pub robot: u32,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// g, g1, g2, g3 of the plan for this tick; none when the robot had no
    /// plan (arrived, lost, or the final tick).
    pub terms: Option<[f64; 4]>,
    /// What the robot was doing at the tick, as the world saw it once the
    /// tick's plans were in (a planner found dead at the tick is lost);
    /// none in files written before the column. (Timings are not in this
    /// file, so a seeded lockstep run's is the same byte for byte; each
    /// plan's are in [`RobotLatencyRow`].)
    pub status: Option<RobotStatus>,
}

impl Row for TrajectoryRow {
    const COLUMNS: &'static [Column] = &[
        column("tick", "the tick"),
        column("robot", "the robot's id"),
        column("x", "its position at the tick, m"),
        column("y", "its position at the tick, m"),
        column("theta", "its heading, radians"),
        column(
            "g",
            "the objective of the plan made at the tick (empty: no plan, as when \
             arrived, lost, or at the last tick)",
        ),
        column("g1", "the plan's goal term"),
        column("g2", "the plan's obstacle term"),
        column("g3", "the plan's robot term"),
        column(
            "status",
            "moving, holding (its plan missing or refused), planner-lost or arrived",
        ),
    ];
    const REQUIRED: usize = 9;

    fn write_line(&self, out: &mut String) {
        let _ = write!(out, "{},{},", self.tick, self.robot);
        for v in [self.x, self.y, self.theta] {
            real_cell(out, v);
            out.push(',');
        }
        let terms = self.terms.unwrap_or([f64::NAN; 4]);
        for v in terms {
            real_cell(out, v);
            out.push(',');
        }
        out.push_str(self.status.map_or("", RobotStatus::name));
        out.push('\n');
    }

    fn read(cells: &Cells<'_>) -> Result<Self, String> {
        let terms = [
            cells.optional_real(5)?,
            cells.optional_real(6)?,
            cells.optional_real(7)?,
            cells.optional_real(8)?,
        ];
        let terms = match terms {
            [Some(g), Some(g1), Some(g2), Some(g3)] => Some([g, g1, g2, g3]),
            [None, None, None, None] => None,
            _ => return Err("`g`..`g3`: some terms are given and some are not".into()),
        };
        let status = match cells.text(9)? {
            "" => None,
            name => Some(RobotStatus::from_name(name).ok_or_else(|| {
                format!("`status`: {name:?} is not one of moving, arrived, holding, planner-lost")
            })?),
        };
        Ok(Self {
            tick: cells.number(0)?,
            robot: cells.number(1)?,
            x: cells.real(2)?,
            y: cells.real(3)?,
            theta: cells.real(4)?,
            terms,
            status,
        })
    }
}

/// `latency.csv`: one row per tick that had plans, microseconds; the
/// slowest planner of the tick for each hop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatencyRow {
    pub tick: u64,
    pub plans: u64,
    pub round_trip_us: f64,
    pub down_max_us: f64,
    pub compute_max_us: f64,
    pub up_max_us: f64,
}

impl Row for LatencyRow {
    const COLUMNS: &'static [Column] = &[
        column("tick", "the tick"),
        column("plans", "plans that came for the tick"),
        column(
            "round_trip_us",
            "the tick's publish to its last plan's arrival at the world, µs",
        ),
        column(
            "down_max_us",
            "the slowest planner's publish-to-receive of the state, µs",
        ),
        column("compute_max_us", "the slowest planner's planning, µs"),
        column(
            "up_max_us",
            "the slowest planner's send-to-arrival of the plan, µs",
        ),
    ];

    fn write_line(&self, out: &mut String) {
        let _ = write!(out, "{},", self.tick);
        self.write_hops(out);
    }

    fn read(cells: &Cells<'_>) -> Result<Self, String> {
        Self::read_from(cells, cells.number(0)?, 1)
    }
}

impl LatencyRow {
    /// One more plan in the tick, its hops in ns: the row keeps the slowest.
    pub fn count_plan(&mut self, down_ns: u64, compute_ns: u64, up_ns: u64) {
        let us = |ns: u64| ns as f64 / 1e3;
        self.plans += 1;
        self.down_max_us = self.down_max_us.max(us(down_ns));
        self.compute_max_us = self.compute_max_us.max(us(compute_ns));
        self.up_max_us = self.up_max_us.max(us(up_ns));
    }

    /// `plans` and the hops, from `plans` on, with the end of line.
    fn write_hops(&self, out: &mut String) {
        let _ = writeln!(
            out,
            "{},{:.3},{:.3},{:.3},{:.3}",
            self.plans, self.round_trip_us, self.down_max_us, self.compute_max_us, self.up_max_us
        );
    }

    /// The row of `tick` whose `plans` column is number `first`.
    fn read_from(cells: &Cells<'_>, tick: u64, first: usize) -> Result<Self, String> {
        Ok(Self {
            tick,
            plans: cells.number(first)?,
            round_trip_us: cells.real(first + 1)?,
            down_max_us: cells.real(first + 2)?,
            compute_max_us: cells.real(first + 3)?,
            up_max_us: cells.real(first + 4)?,
        })
    }
}

/// One host's share of a tick of `latency.csv`: the same columns over the
/// robots planned on that host only, `round_trip_us` to the last of their
/// plans. Hosts are `local` and each joined host (`fleet run --remote`).
#[derive(Debug, Clone, PartialEq)]
pub struct HostLatencyRow {
    pub host: String,
    pub latency: LatencyRow,
}

impl Row for HostLatencyRow {
    const COLUMNS: &'static [Column] = &[
        column("tick", "the tick"),
        column("host", "`local`, or a joined host's name"),
        column("plans", "plans of the host's robots that came for the tick"),
        column(
            "round_trip_us",
            "the tick's publish to the arrival of the host's last plan, µs",
        ),
        column("down_max_us", "as in latency.csv, over the host's robots"),
        column(
            "compute_max_us",
            "as in latency.csv, over the host's robots",
        ),
        column("up_max_us", "as in latency.csv, over the host's robots"),
    ];

    fn write_line(&self, out: &mut String) {
        let _ = write!(out, "{},{},", self.latency.tick, self.host);
        self.latency.write_hops(out);
    }

    fn read(cells: &Cells<'_>) -> Result<Self, String> {
        Ok(Self {
            host: cells.text(1)?.to_string(),
            latency: LatencyRow::read_from(cells, cells.number(0)?, 2)?,
        })
    }
}

/// `latency-by-robot.csv`: one row per plan accepted, µs: each robot's
/// hops for the tick it answered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotLatencyRow {
    pub tick: u64,
    pub robot: u32,
    pub down_us: f64,
    pub compute_us: f64,
    pub up_us: f64,
    /// The tick's publish to this plan's arrival at the world.
    pub round_trip_us: f64,
}

impl Row for RobotLatencyRow {
    const COLUMNS: &'static [Column] = &[
        column("tick", "the tick the plan answered"),
        column("robot", "the robot's id"),
        column(
            "down_us",
            "the tick's publish to the planner's receive of the state, µs",
        ),
        column("compute_us", "the planner's planning, µs"),
        column("up_us", "the plan's send to its arrival at the world, µs"),
        column(
            "round_trip_us",
            "the tick's publish to this plan's arrival at the world, µs",
        ),
    ];

    fn write_line(&self, out: &mut String) {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{}",
            self.tick, self.robot, self.down_us, self.compute_us, self.up_us, self.round_trip_us
        );
    }

    fn read(cells: &Cells<'_>) -> Result<Self, String> {
        Ok(Self {
            tick: cells.number(0)?,
            robot: cells.number(1)?,
            down_us: cells.real(2)?,
            compute_us: cells.real(3)?,
            up_us: cells.real(4)?,
            round_trip_us: cells.real(5)?,
        })
    }
}

/// The header line of `R`'s file, with its end of line.
pub fn header<R: Row>() -> String {
    let names: Vec<&str> = R::COLUMNS.iter().map(|c| c.name).collect();
    names.join(",") + "\n"
}

/// Writes a CSV file of the run directory so that it always ends on a row
/// boundary: rows are gathered with [`push`](Self::push) and reach the file
/// together, in one write, at [`commit`](Self::commit). A process killed at
/// any moment leaves every committed row whole (a crash can at worst cut
/// the one write it was in, which the reader reports as a torn last row).
pub struct TableWriter<R: Row> {
    file: File,
    path: PathBuf,
    pending: String,
    _row: PhantomData<R>,
}

impl<R: Row> TableWriter<R> {
    /// Creates (or truncates) the file and writes its header.
    pub fn create(path: &Path) -> Result<Self, RunDirError> {
        let write_error = |source| RunDirError::Write {
            path: path.to_path_buf(),
            source,
        };
        let mut file = File::create(path).map_err(write_error)?;
        file.write_all(header::<R>().as_bytes())
            .map_err(write_error)?;
        Ok(Self {
            file,
            path: path.to_path_buf(),
            pending: String::new(),
            _row: PhantomData,
        })
    }

    /// Adds a row to the next commit.
    pub fn push(&mut self, row: &R) {
        row.write_line(&mut self.pending);
    }

    /// Writes every row pushed since the last commit, in one write. The
    /// buffer keeps its capacity, so a steady tick loop does not allocate.
    pub fn commit(&mut self) -> Result<(), RunDirError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let written = self.file.write_all(self.pending.as_bytes());
        self.pending.clear();
        written.map_err(|source| RunDirError::Write {
            path: self.path.clone(),
            source,
        })
    }
}

fn read_text(path: &Path) -> Result<String, RunDirError> {
    std::fs::read_to_string(path).map_err(|source| RunDirError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads every row of `R`'s file at `path`. The header may order the
/// columns differently or add some; a missing column, a cell that does not
/// parse, or a last row without its end of line (a torn write,
/// [`RunDirError::Torn`]) is an error naming the line.
pub fn read_table<R: Row>(path: &Path) -> Result<Vec<R>, RunDirError> {
    parse_table(&read_text(path)?, path)
}

/// [`read_table`], but a torn last row is left out rather than refused:
/// for drawing what a crashed run left. Returns the rows and the line
/// number of the torn row, if there was one.
pub fn read_whole_rows<R: Row>(path: &Path) -> Result<(Vec<R>, Option<usize>), RunDirError> {
    let text = read_text(path)?;
    match parse_table(&text, path) {
        Err(RunDirError::Torn { line, .. }) => {
            let whole = text.rfind('\n').map_or("", |end| &text[..=end]);
            Ok((parse_table(whole, path)?, Some(line)))
        }
        other => Ok((other?, None)),
    }
}

/// [`read_table`] on text already read; `path` names it in errors.
pub fn parse_table<R: Row>(text: &str, path: &Path) -> Result<Vec<R>, RunDirError> {
    let at = |line: usize, message: String| RunDirError::Row {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut lines = text.split_inclusive('\n').enumerate();
    let Some((_, first)) = lines.next() else {
        return Err(at(1, "empty file, expected a header line".into()));
    };
    let names: Vec<&str> = first.trim_end().split(',').map(str::trim).collect();
    let mut positions = Vec::with_capacity(R::COLUMNS.len());
    for (k, want) in R::COLUMNS.iter().map(|c| c.name).enumerate() {
        match names.iter().position(|n| *n == want) {
            Some(p) => positions.push(p),
            None if k >= R::REQUIRED => positions.push(ABSENT),
            None => {
                return Err(at(
                    1,
                    format!(
                        "header has no `{want}` column (header: {:?})",
                        first.trim_end()
                    ),
                ))
            }
        }
    }
    let mut rows = Vec::new();
    for (i, line) in lines {
        let number = i + 1;
        if !line.ends_with('\n') {
            return Err(RunDirError::Torn {
                path: path.to_path_buf(),
                line: number,
            });
        }
        let line = line.trim_end();
        if line.is_empty() {
            continue;
        }
        let cells = Cells {
            columns: R::COLUMNS,
            positions: &positions,
            cells: line.split(',').map(str::trim).collect(),
        };
        rows.push(R::read(&cells).map_err(|message| at(number, message))?);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path() -> &'static Path {
        Path::new("run/trajectory.csv")
    }

    #[test]
    fn trajectory_rows_round_trip_exactly() {
        let rows = [
            TrajectoryRow {
                tick: 3,
                robot: 1,
                x: 0.1 + 0.2,
                y: -1.0e-17,
                theta: std::f64::consts::PI,
                terms: Some([1.5, 2.0 / 3.0, 0.0, 1e300]),
                status: Some(RobotStatus::Holding),
            },
            TrajectoryRow {
                tick: 4,
                robot: 0,
                x: 2.0,
                y: 2.0,
                theta: 0.0,
                terms: None,
                status: Some(RobotStatus::PlannerLost),
            },
        ];
        let mut text = header::<TrajectoryRow>();
        rows.iter().for_each(|r| r.write_line(&mut text));
        assert!(
            text.starts_with("tick,robot,x,y,theta,g,g1,g2,g3,status\n"),
            "{text}"
        );
        assert!(text.ends_with("4,0,2,2,0,,,,,planner-lost\n"), "{text}");
        let back: Vec<TrajectoryRow> = parse_table(&text, path()).unwrap();
        assert_eq!(back, rows);
    }

    /// A file written before `status` still reads; a status nobody writes
    /// is refused by name.
    #[test]
    fn trajectories_without_the_later_columns_read() {
        let old = "tick,robot,x,y,theta,g,g1,g2,g3\n0,0,1,2,0,,,,\n";
        let rows: Vec<TrajectoryRow> = parse_table(old, path()).unwrap();
        assert_eq!(rows[0].status, None);
        let head = header::<TrajectoryRow>();
        let bad = parse_table::<TrajectoryRow>(&format!("{head}0,0,1,2,0,,,,,flying\n"), path())
            .unwrap_err()
            .to_string();
        assert!(bad.contains(":2") && bad.contains("flying"), "{bad}");
    }

    #[test]
    fn latency_rows_round_trip_to_the_nanosecond() {
        let row = LatencyRow {
            tick: 7,
            plans: 20,
            round_trip_us: 1234.567,
            down_max_us: 0.001,
            compute_max_us: 40.0,
            up_max_us: 5.5,
        };
        let mut text = header::<LatencyRow>();
        row.write_line(&mut text);
        let back: Vec<LatencyRow> = parse_table(&text, Path::new("latency.csv")).unwrap();
        assert_eq!(back, vec![row]);
    }

    #[test]
    fn columns_are_found_by_name() {
        let text = "x,tick,extra,robot,y,theta,g3,g2,g1,g\n1.5,2,?,0,3,0,,,,\n";
        let rows: Vec<TrajectoryRow> = parse_table(text, path()).unwrap();
        assert_eq!((rows[0].tick, rows[0].x, rows[0].y), (2, 1.5, 3.0));
    }

    #[test]
    fn errors_name_the_line_and_the_column() {
        let e = |text: &str| {
            parse_table::<TrajectoryRow>(text, path())
                .unwrap_err()
                .to_string()
        };
        let head = header::<TrajectoryRow>();
        assert!(e("").contains("trajectory.csv:1"), "{}", e(""));
        let no_y = e("tick,robot,x\n");
        assert!(no_y.contains(":1") && no_y.contains("`y`"), "{no_y}");
        let bad = e(&format!("{head}0,0,1,2,0,,,,,\n0,1,zero.25,2,0,,,,,\n"));
        assert!(
            bad.contains("trajectory.csv:3") && bad.contains("zero.25"),
            "{bad}"
        );
        let torn = e(&format!("{head}0,0,1,2,0,,,,,\n0,1,1,2"));
        assert!(torn.contains(":3") && torn.contains("torn"), "{torn}");
        let short = e(&format!("{head}0,0,1\n"));
        assert!(short.contains(":2") && short.contains("cells"), "{short}");
        let half = e(&format!("{head}0,0,1,2,0,1,,,,\n"));
        assert!(half.contains("some terms"), "{half}");
        let nan = e(&format!("{head}0,0,NaN,2,0,,,,,\n"));
        assert!(nan.contains("not finite"), "{nan}");
    }

    /// What a crash left whole reads, and the torn row is named.
    #[test]
    fn a_torn_last_row_can_be_left_out() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trajectory.csv");
        let head = header::<TrajectoryRow>();
        std::fs::write(&path, format!("{head}0,0,1,2,0,,,,,\n0,1,1,2")).unwrap();
        assert!(matches!(
            read_table::<TrajectoryRow>(&path),
            Err(RunDirError::Torn { line: 3, .. })
        ));
        let (rows, torn) = read_whole_rows::<TrajectoryRow>(&path).unwrap();
        assert_eq!((rows.len(), torn), (1, Some(3)));
        std::fs::write(&path, format!("{head}0,0,1,2,0,,,,,\n")).unwrap();
        assert_eq!(read_whole_rows::<TrajectoryRow>(&path).unwrap().1, None);
    }

    /// Rows reach the file only at a commit, all of them at once.
    #[test]
    fn a_writer_commits_whole_rows() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("latency.csv");
        let mut w = TableWriter::<LatencyRow>::create(&path).unwrap();
        let row = |tick| LatencyRow {
            tick,
            plans: 1,
            round_trip_us: 1.0,
            down_max_us: 0.0,
            compute_max_us: 0.0,
            up_max_us: 0.0,
        };
        w.push(&row(0));
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            header::<LatencyRow>()
        );
        w.commit().unwrap();
        w.push(&row(1));
        w.push(&row(2));
        w.commit().unwrap();
        let rows = read_table::<LatencyRow>(&path).unwrap();
        assert_eq!(rows, vec![row(0), row(1), row(2)]);
    }
}
