//! Sapientino maps: gym-sapientino's text format, the built-in maps, and a parser whose errors
//! name the source, line and column.
//!
//! ## Format
//! One text line per grid row, top row first. A `|` at the start and at the end of a line is
//! stripped (gym-sapientino writes its maps that way); every row must then have the same
//! width. Cell characters: space = blank, `#` = wall, and
//!
//! | char | colour | char | colour | char | colour |
//! |---|---|---|---|---|---|
//! | `r` | red | `y` | yellow | `B` | brown |
//! | `g` | green | `p` | pink | `G` | gray |
//! | `b` | blue | `o` | orange | `P` | purple |
//!
//! Cell (column j, row i) is centred at (x = j, y = i) and spans ±0.5: y grows downward.
//! Trailing empty lines (and a `\r` before each newline) are ignored. A map needs at least one
//! cell that is not a wall.
//!
//! ```
//! use navrl_env::sapientino::{Cell, Colour, SapientinoMap};
//! let map = SapientinoMap::parse("|r #|\n|  b|\n", "inline").unwrap();
//! assert_eq!((map.cols(), map.rows()), (3, 2));
//! assert_eq!(map.cell(0, 0), Cell::Colour(Colour::Red));
//! assert_eq!(map.cell(2, 0), Cell::Wall);
//! assert_eq!(map.colours(), vec![Colour::Red, Colour::Blue]);
//!
//! let err = SapientinoMap::parse("|r x|\n", "inline").unwrap_err();
//! assert_eq!(err.to_string(), "inline:1:4: unknown character `x` \
//!     (expected space, #, or one of r g b y p o B G P)");
//! ```
//!
//! Parsing is linear in the file size.

use crate::replay::Scene;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// The nine Sapientino colours, in gym-sapientino's order (which is also the order of
/// propositions and of the colour one-hot features).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Colour {
    /// `r`
    Red,
    /// `g`
    Green,
    /// `b`
    Blue,
    /// `y`
    Yellow,
    /// `p`
    Pink,
    /// `o`
    Orange,
    /// `B`
    Brown,
    /// `G`
    Gray,
    /// `P`
    Purple,
}

impl Colour {
    /// All colours, in proposition order.
    pub const ALL: [Colour; 9] = [
        Colour::Red,
        Colour::Green,
        Colour::Blue,
        Colour::Yellow,
        Colour::Pink,
        Colour::Orange,
        Colour::Brown,
        Colour::Gray,
        Colour::Purple,
    ];

    /// The proposition name, e.g. `"red"`.
    pub fn name(self) -> &'static str {
        match self {
            Colour::Red => "red",
            Colour::Green => "green",
            Colour::Blue => "blue",
            Colour::Yellow => "yellow",
            Colour::Pink => "pink",
            Colour::Orange => "orange",
            Colour::Brown => "brown",
            Colour::Gray => "gray",
            Colour::Purple => "purple",
        }
    }

    /// The map character, e.g. `'r'`.
    pub fn symbol(self) -> char {
        match self {
            Colour::Red => 'r',
            Colour::Green => 'g',
            Colour::Blue => 'b',
            Colour::Yellow => 'y',
            Colour::Pink => 'p',
            Colour::Orange => 'o',
            Colour::Brown => 'B',
            Colour::Gray => 'G',
            Colour::Purple => 'P',
        }
    }

    /// The colour a map character stands for.
    pub fn from_symbol(c: char) -> Option<Colour> {
        Colour::ALL.into_iter().find(|col| col.symbol() == c)
    }

    /// The colour named `name` (a proposition name).
    pub fn from_name(name: &str) -> Option<Colour> {
        Colour::ALL.into_iter().find(|col| col.name() == name)
    }

    /// An RGB triple for pictures.
    pub fn rgb(self) -> (u8, u8, u8) {
        match self {
            Colour::Red => (220, 40, 40),
            Colour::Green => (40, 170, 60),
            Colour::Blue => (40, 90, 220),
            Colour::Yellow => (240, 210, 40),
            Colour::Pink => (245, 140, 200),
            Colour::Orange => (250, 140, 30),
            Colour::Brown => (140, 85, 40),
            Colour::Gray => (150, 150, 150),
            Colour::Purple => (140, 60, 180),
        }
    }
}

impl fmt::Display for Colour {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One grid cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Cell {
    /// A free cell without colour.
    Blank,
    /// A wall: the robot cannot enter it.
    Wall,
    /// A free, coloured cell.
    Colour(Colour),
}

impl Cell {
    /// Whether the robot may stand here.
    #[inline]
    pub fn is_free(self) -> bool {
        !matches!(self, Cell::Wall)
    }
}

/// Why a map could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{source_name}{}: {kind}", position(*.line, *.column))]
pub struct MapError {
    /// The map's source: a built-in name or a file path.
    pub source_name: String,
    /// 1-based line of the problem, when it has one.
    pub line: Option<usize>,
    /// 1-based character column of the problem (counting the `|`), when it has one.
    pub column: Option<usize>,
    /// What was wrong.
    pub kind: MapErrorKind,
}

fn position(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(":{l}:{c}"),
        (Some(l), None) => format!(":{l}"),
        _ => String::new(),
    }
}

/// The kinds of [`MapError`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MapErrorKind {
    /// A character that is neither space, `#`, nor a colour letter.
    #[error("unknown character `{0}` (expected space, #, or one of r g b y p o B G P)")]
    UnknownCharacter(char),
    /// A row whose width differs from the first row's.
    #[error("row has {found} cells, but the first row has {expected}")]
    RaggedRow {
        /// The first row's width.
        expected: usize,
        /// This row's width.
        found: usize,
    },
    /// No rows at all, or rows of width 0.
    #[error("the map is empty")]
    Empty,
    /// Every cell is a wall.
    #[error("the map has no free cell (every cell is a wall)")]
    NoFreeCell,
    /// A replay scene that was not made by Sapientino.
    #[error("the scene is not a Sapientino grid")]
    NotASapientinoScene,
    /// A scene cell of a kind that is neither `wall` nor a colour name.
    #[error("unknown cell kind `{0}` in the scene")]
    UnknownCellKind(String),
    /// The map file could not be read.
    #[error("cannot read the map file: {0}")]
    Io(String),
}

/// The maps shipped with navrl, by name: the report's four and gym-sapientino's two.
pub const BUILTIN_MAPS: &[(&str, &str)] = &[
    (
        "report-map1",
        include_str!("../../data/sapientino/report-map1.txt"),
    ),
    (
        "report-map2",
        include_str!("../../data/sapientino/report-map2.txt"),
    ),
    (
        "report-map3",
        include_str!("../../data/sapientino/report-map3.txt"),
    ),
    (
        "report-map4",
        include_str!("../../data/sapientino/report-map4.txt"),
    ),
    (
        "gym-sapientino-default",
        include_str!("../../data/sapientino/gym-sapientino-default.txt"),
    ),
    (
        "gym-sapientino-map1",
        include_str!("../../data/sapientino/gym-sapientino-map1.txt"),
    ),
];

/// A Sapientino grid: walls, blank and coloured cells.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SapientinoMap {
    name: String,
    rows: usize,
    cols: usize,
    /// Row-major cells, `cells[row * cols + col]`.
    cells: Vec<Cell>,
}

impl SapientinoMap {
    /// Parses map text; `source_name` names it in errors (a file path or a built-in name).
    pub fn parse(text: &str, source_name: &str) -> Result<Self, MapError> {
        let err = |line, column, kind| MapError {
            source_name: source_name.to_string(),
            line,
            column,
            kind,
        };
        let mut lines: Vec<&str> = text
            .split('\n')
            .map(|l| l.strip_suffix('\r').unwrap_or(l))
            .collect();
        while lines.last().is_some_and(|l| l.is_empty()) {
            lines.pop();
        }
        let mut cells = Vec::new();
        let mut cols = None;
        for (i, raw) in lines.iter().enumerate() {
            let line_no = i + 1;
            let (body, offset) = match raw.strip_prefix('|') {
                Some(rest) => (rest, 1),
                None => (*raw, 0),
            };
            let body = body.strip_suffix('|').unwrap_or(body);
            let mut width = 0;
            for (j, ch) in body.chars().enumerate() {
                let cell = match ch {
                    ' ' => Cell::Blank,
                    '#' => Cell::Wall,
                    c => match Colour::from_symbol(c) {
                        Some(col) => Cell::Colour(col),
                        None => {
                            return Err(err(
                                Some(line_no),
                                Some(j + offset + 1),
                                MapErrorKind::UnknownCharacter(c),
                            ));
                        }
                    },
                };
                cells.push(cell);
                width += 1;
            }
            match cols {
                None => cols = Some(width),
                Some(expected) if expected != width => {
                    // Point at the first missing cell, or at the first extra one.
                    let column = expected.min(width) + offset + 1;
                    return Err(err(
                        Some(line_no),
                        Some(column),
                        MapErrorKind::RaggedRow {
                            expected,
                            found: width,
                        },
                    ));
                }
                Some(_) => {}
            }
        }
        let cols = cols.unwrap_or(0);
        if cols == 0 {
            return Err(err(None, None, MapErrorKind::Empty));
        }
        if !cells.iter().any(|c| c.is_free()) {
            return Err(err(None, None, MapErrorKind::NoFreeCell));
        }
        Ok(Self {
            name: source_name.to_string(),
            rows: lines.len(),
            cols,
            cells,
        })
    }

    /// A built-in map by name (see [`BUILTIN_MAPS`]).
    pub fn builtin(name: &str) -> Option<Self> {
        BUILTIN_MAPS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, text)| {
                // The built-in maps are tested to parse.
                Self::parse(text, n).expect("built-in map parses")
            })
    }

    /// A built-in map if `spec` is one's name, otherwise the map file at path `spec`.
    pub fn load(spec: &str) -> Result<Self, MapError> {
        if let Some(map) = Self::builtin(spec) {
            return Ok(map);
        }
        Self::from_file(Path::new(spec))
    }

    /// Reads and parses a map file.
    pub fn from_file(path: &Path) -> Result<Self, MapError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            let hint = if e.kind() == std::io::ErrorKind::NotFound {
                format!(
                    "{e} (not a file, nor a built-in map: {})",
                    BUILTIN_MAPS
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            } else {
                e.to_string()
            };
            MapError {
                source_name: name.clone(),
                line: None,
                column: None,
                kind: MapErrorKind::Io(hint),
            }
        })?;
        Self::parse(&text, &name)
    }

    /// The name the map was loaded under (built-in name or file path).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of rows (the y extent).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns (the x extent).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The cell at column `col`, row `row`. Panics outside the grid.
    #[inline]
    pub fn cell(&self, col: usize, row: usize) -> Cell {
        assert!(col < self.cols && row < self.rows, "cell outside the map");
        self.cells[row * self.cols + col]
    }

    /// The colours present on the map, in [`Colour::ALL`] order.
    pub fn colours(&self) -> Vec<Colour> {
        Colour::ALL
            .into_iter()
            .filter(|c| self.cells.contains(&Cell::Colour(*c)))
            .collect()
    }

    /// The map as a replay [`Scene`] (env `"sapientino"`, y down, one entry per non-blank
    /// cell), as [`crate::Env::scene`] reports it.
    pub fn to_scene(&self) -> Scene {
        let mut cells = Vec::new();
        for row in 0..self.rows {
            for col in 0..self.cols {
                let kind = match self.cell(col, row) {
                    Cell::Blank => continue,
                    Cell::Wall => "wall".to_string(),
                    Cell::Colour(c) => c.name().to_string(),
                };
                cells.push(crate::replay::Cell {
                    col: col as u32,
                    row: row as u32,
                    kind,
                });
            }
        }
        Scene {
            env: "sapientino".into(),
            bounds: [-0.5, -0.5, self.cols as f64 - 0.5, self.rows as f64 - 0.5],
            y_down: true,
            cells,
            robot_radius: 0.15,
            ..Scene::default()
        }
    }

    /// Rebuilds a map from a replay [`Scene`] made by [`SapientinoMap::to_scene`] (for
    /// drawing a recorded episode). `source_name` names the scene in errors.
    pub fn from_scene(scene: &Scene, source_name: &str) -> Result<Self, MapError> {
        let err = |kind| MapError {
            source_name: source_name.to_string(),
            line: None,
            column: None,
            kind,
        };
        let cols = (scene.bounds[2] + 0.5).round();
        let rows = (scene.bounds[3] + 0.5).round();
        if scene.env != "sapientino" || !(cols >= 1.0 && rows >= 1.0) || cols * rows > 1e7 {
            return Err(err(MapErrorKind::NotASapientinoScene));
        }
        let (cols, rows) = (cols as usize, rows as usize);
        let mut cells = vec![Cell::Blank; rows * cols];
        for c in &scene.cells {
            let (col, row) = (c.col as usize, c.row as usize);
            if col >= cols || row >= rows {
                return Err(err(MapErrorKind::NotASapientinoScene));
            }
            cells[row * cols + col] = if c.kind == "wall" {
                Cell::Wall
            } else {
                match Colour::from_name(&c.kind) {
                    Some(colour) => Cell::Colour(colour),
                    None => return Err(err(MapErrorKind::UnknownCellKind(c.kind.clone()))),
                }
            };
        }
        if !cells.iter().any(|c| c.is_free()) {
            return Err(err(MapErrorKind::NoFreeCell));
        }
        Ok(Self {
            name: source_name.to_string(),
            rows,
            cols,
            cells,
        })
    }

    /// The map in its text format (with `|` at both ends of each row), which parses back to
    /// the same cells.
    pub fn to_text(&self) -> String {
        let mut s = String::with_capacity(self.rows * (self.cols + 3));
        for row in 0..self.rows {
            s.push('|');
            for col in 0..self.cols {
                s.push(match self.cell(col, row) {
                    Cell::Blank => ' ',
                    Cell::Wall => '#',
                    Cell::Colour(c) => c.symbol(),
                });
            }
            s.push_str("|\n");
        }
        s
    }
}
