//! Every failure of the core is a value of one of these types: firmware cannot afford a panic.

/// Which caller-provided buffer ran out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Buffer {
    /// Edge storage of a graph.
    Edges,
    /// Vertex (pose id) storage of a graph.
    Vertices,
    /// Initial-guess pose storage of a graph.
    Poses,
    /// The vertex-id lookup table of the reader.
    IdTable,
    /// The reader's line buffer.
    Line,
    /// The f64 elements of a workspace.
    F64,
    /// The index elements of a workspace.
    Index,
    /// A workspace as a whole (counts in bytes).
    Workspace,
    /// An output buffer supplied by the caller.
    Output,
}

/// Which weight of an edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Weight {
    /// Rotational concentration kappa.
    Kappa,
    /// Translational precision tau.
    Tau,
}

/// Problems with a measurement graph. `edge` is the 0-based index of the edge in insertion order.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum GraphError {
    /// A buffer supplied by the caller is full.
    Capacity { buffer: Buffer, capacity: usize },
    /// The graph has no edges.
    Empty,
    /// Dimension other than 2 or 3, or an edge of another dimension than the graph's.
    Dimension { expected: u8, found: u8 },
    /// An edge from a vertex to itself (original vertex id).
    SelfLoop { edge: usize, vertex: u64 },
    /// A dense vertex index at or past the vertex count.
    VertexOutOfRange { edge: usize, vertex: u32, n: usize },
    /// A NaN or infinity in an edge.
    NonFinite { edge: usize },
    /// kappa or tau not strictly positive.
    NonPositiveWeight {
        edge: usize,
        weight: Weight,
        value: f64,
    },
    /// The rotation of an edge is not orthonormal with determinant +1 (`error` is ||R^T R - I||_max or |det - 1|).
    NotRotation { edge: usize, error: f64 },
    /// Too many vertices for 32-bit indices or for the requested capacity.
    TooManyVertices { n: usize },
    /// Two initial guesses with different values for one vertex (original id).
    DuplicateVertex { vertex: u64 },
}

/// What was wrong with one line of a g2o file.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ParseErrorKind {
    /// The line is longer than the reader's line buffer.
    LineTooLong { capacity: usize },
    /// The line is not valid UTF-8/ASCII.
    InvalidText,
    /// A tag the reader does not know (e.g. landmark types), and skipping is off.
    UnknownTag,
    /// Fewer fields than the tag needs.
    MissingField { index: u8 },
    /// More fields than the tag takes.
    ExtraField { index: u8 },
    /// A field that is not a number of the expected kind.
    BadNumber { index: u8 },
    /// A number that is NaN or infinite.
    NonFinite { index: u8 },
    /// An edge from a vertex to itself.
    SelfLoop { vertex: u64 },
    /// A 2D tag in a 3D file or the other way round.
    MixedDimension { file_d: u8, line_d: u8 },
    /// A block of the information matrix that the model uses is not positive definite: the 2x2
    /// translational block or I33 in 2D, the translational or the rotational 3x3 block in 3D. (The
    /// coupling between them is not used; an indefinite whole matrix is only a warning.)
    InformationNotPositiveDefinite,
    /// A zero or non-finite quaternion.
    BadQuaternion,
    /// kappa or tau derived from the information matrix is not positive and finite.
    BadWeight { weight: Weight },
    /// A graph-level error raised while adding this line (e.g. capacity).
    Graph(GraphError),
    /// The byte source failed.
    Io,
}

/// A g2o parse error, with the 1-based line number it occurred on.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ParseError {
    /// 1-based line number (0 when the error is about the whole file, e.g. no edges).
    pub line: usize,
    /// What was wrong.
    pub kind: ParseErrorKind,
}

impl core::fmt::Display for ParseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "line {}: {:?}", self.line, self.kind)
    }
}

impl core::fmt::Display for GraphError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        core::fmt::Debug::fmt(self, f)
    }
}
