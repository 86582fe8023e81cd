//! Stanford PLY meshes (the format of pbrt-v4's and Mitsuba's meshes and of the Stanford
//! scans): ASCII and binary, little and big endian, polygons fanned into triangles,
//! per-vertex normals and texture coordinates when the file has them.
//!
//! A small reader rather than a crate: the format is a header and flat records, and every
//! error can then say where it is (line:column in the header and in ASCII data, the byte
//! offset in binary data), as the scene file's and the OBJ's do. Counts in the header are
//! not trusted for allocation: a header that promises more than the file holds fails at
//! the end of the data, having reserved no more than the file's size allows.

use std::fmt;

/// A PLY mesh as read, in the file's own (object) space.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlyMesh {
    pub positions: Vec<[f64; 3]>,
    /// Per vertex, when the vertex element has `nx`, `ny` and `nz`.
    pub normals: Option<Vec<[f64; 3]>>,
    /// Per vertex, when it has `u`/`v`, `s`/`t` or `texture_u`/`texture_v` (as OBJ's `vt`:
    /// v grows upwards).
    pub uvs: Option<Vec<[f64; 2]>>,
    /// Triangles: each face of n ≥ 3 vertices as the fan (0, i, i+1).
    pub triangles: Vec<[u32; 3]>,
}

/// What is wrong with a PLY file, and where.
#[derive(Debug, Clone, PartialEq)]
pub struct PlyError {
    pub at: Location,
    pub message: String,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Location {
    /// 1-based line and column (the header, ASCII data).
    Text { line: usize, column: usize },
    /// Byte offset from the start of the file (binary data).
    Byte(usize),
}

impl fmt::Display for PlyError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self.at {
            Location::Text { line, column } => write!(f, "{line}:{column}: {}", self.message),
            Location::Byte(offset) => write!(f, "byte {offset}: {}", self.message),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Encoding {
    Ascii,
    LittleEndian,
    BigEndian,
}

/// A scalar type of the header (`char` … `double`, or their `int8` … `float64` names).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Debug, Clone)]
enum Property {
    Scalar {
        name: String,
        kind: Scalar,
    },
    List {
        name: String,
        count: Scalar,
        item: Scalar,
    },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
    /// Where the `element` line is, for errors about the element as a whole.
    line: usize,
}

/// Reads a PLY file's bytes.
pub fn parse(bytes: &[u8]) -> Result<PlyMesh, PlyError> {
    let (encoding, elements, data_start) = header(bytes)?;
    let mut data = match encoding {
        Encoding::Ascii => Data::Text(TextData::new(bytes, data_start)),
        Encoding::LittleEndian | Encoding::BigEndian => Data::Binary {
            bytes,
            at: data_start,
            big_endian: encoding == Encoding::BigEndian,
        },
    };
    let mut mesh = PlyMesh::default();
    let mut vertex_count = None;
    for element in &elements {
        match element.name.as_str() {
            "vertex" => {
                read_vertices(&mut data, element, &mut mesh)?;
                vertex_count = Some(mesh.positions.len());
            }
            "face" => {
                let Some(vertices) = vertex_count else {
                    return Err(text_error(
                        element.line,
                        1,
                        "element face comes before element vertex: faces index the vertices read before them",
                    ));
                };
                read_faces(&mut data, element, vertices, &mut mesh)?;
            }
            // Edges, materials and anything else: read past.
            _ => {
                for _ in 0..element.count {
                    for property in &element.properties {
                        match property {
                            Property::Scalar { kind, .. } => {
                                data.number(*kind, &element.name)?;
                            }
                            Property::List { count, item, .. } => {
                                let n = data.list_length(*count, &element.name)?;
                                for _ in 0..n {
                                    data.number(*item, &element.name)?;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    if vertex_count.is_none() {
        return Err(text_error(1, 1, "the header declares no `element vertex`"));
    }
    Ok(mesh)
}

fn text_error(line: usize, column: usize, message: impl Into<String>) -> PlyError {
    PlyError {
        at: Location::Text { line, column },
        message: message.into(),
    }
}

/// The header: encoding, elements and the offset of the first data byte.
fn header(bytes: &[u8]) -> Result<(Encoding, Vec<Element>, usize), PlyError> {
    let mut at = 0;
    let mut line_number = 0;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        line_number += 1;
        let Some(end) = bytes[at..].iter().position(|&b| b == b'\n') else {
            return Err(text_error(
                line_number,
                1,
                if line_number == 1 {
                    "not a PLY file: expected `ply` on the first line"
                } else {
                    "the header ends without `end_header`"
                },
            ));
        };
        let raw = &bytes[at..at + end];
        at += end + 1;
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let Ok(line) = std::str::from_utf8(raw) else {
            return Err(text_error(line_number, 1, "the header is not text"));
        };
        let words: Vec<(usize, &str)> = words_with_columns(line);
        let err = |i: usize, message: String| {
            let column = words.get(i).map_or(line.len() + 1, |w| w.0);
            Err(text_error(line_number, column, message))
        };
        if line_number == 1 {
            if line.trim() != "ply" {
                return err(0, "not a PLY file: expected `ply` on the first line".into());
            }
            continue;
        }
        let Some(&(_, keyword)) = words.first() else {
            continue;
        };
        match keyword {
            "comment" | "obj_info" => {}
            "format" => {
                encoding = Some(match words.get(1).map(|w| w.1) {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::LittleEndian,
                    Some("binary_big_endian") => Encoding::BigEndian,
                    other => {
                        return err(
                            1,
                            format!(
                                "format {}: expected ascii, binary_little_endian or binary_big_endian",
                                other.unwrap_or("(missing)")
                            ),
                        );
                    }
                });
                if words.get(2).map(|w| w.1) != Some("1.0") {
                    return err(2, "expected format version 1.0".into());
                }
            }
            "element" => {
                let (Some(name), Some(count)) = (words.get(1), words.get(2)) else {
                    return err(1, "expected `element NAME COUNT`".into());
                };
                let Ok(count) = count.1.parse::<u64>() else {
                    return err(
                        2,
                        format!("element {}: expected a count, got {:?}", name.1, count.1),
                    );
                };
                elements.push(Element {
                    name: name.1.to_string(),
                    count,
                    properties: Vec::new(),
                    line: line_number,
                });
            }
            "property" => {
                let Some(element) = elements.last_mut() else {
                    return err(0, "`property` before any `element`".into());
                };
                let scalar = |i: usize| -> Result<Scalar, PlyError> {
                    let Some(&(column, name)) = words.get(i) else {
                        return Err(text_error(line_number, line.len() + 1, "expected a type"));
                    };
                    Scalar::parse(name).ok_or_else(|| {
                        text_error(
                            line_number,
                            column,
                            format!("unknown type {name:?}: expected char, uchar, short, ushort, int, uint, float or double (or int8 … float64)"),
                        )
                    })
                };
                let property = if words.get(1).map(|w| w.1) == Some("list") {
                    let count = scalar(2)?;
                    if !count.is_integer() {
                        return err(2, "a list's count type must be an integer type".into());
                    }
                    let item = scalar(3)?;
                    let Some(name) = words.get(4) else {
                        return err(
                            4,
                            "expected `property list COUNT_TYPE ITEM_TYPE NAME`".into(),
                        );
                    };
                    Property::List {
                        name: name.1.to_string(),
                        count,
                        item,
                    }
                } else {
                    let kind = scalar(1)?;
                    let Some(name) = words.get(2) else {
                        return err(2, "expected `property TYPE NAME`".into());
                    };
                    Property::Scalar {
                        name: name.1.to_string(),
                        kind,
                    }
                };
                element.properties.push(property);
            }
            "end_header" => break,
            other => {
                return err(
                    0,
                    format!(
                        "unknown header line {other:?}: expected format, element, property, comment or end_header"
                    ),
                );
            }
        }
    }
    let Some(encoding) = encoding else {
        return Err(text_error(2, 1, "the header has no `format` line"));
    };
    Ok((encoding, elements, at))
}

/// The words of `line` with their 1-based columns.
fn words_with_columns(line: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in line
        .char_indices()
        .chain(std::iter::once((line.len(), ' ')))
    {
        match (c.is_whitespace(), start) {
            (false, None) => start = Some(i),
            (true, Some(s)) => {
                out.push((line[..s].chars().count() + 1, &line[s..i]));
                start = None;
            }
            _ => {}
        }
    }
    out
}

fn read_vertices(data: &mut Data, element: &Element, mesh: &mut PlyMesh) -> Result<(), PlyError> {
    let index_of = |names: &[&str]| {
        element.properties.iter().position(
            |p| matches!(p, Property::Scalar { name, .. } if names.contains(&name.as_str())),
        )
    };
    let (Some(x), Some(y), Some(z)) = (index_of(&["x"]), index_of(&["y"]), index_of(&["z"])) else {
        return Err(text_error(
            element.line,
            1,
            "element vertex needs scalar properties x, y and z",
        ));
    };
    let normal = match (index_of(&["nx"]), index_of(&["ny"]), index_of(&["nz"])) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let uv = [
        ["u", "v"],
        ["s", "t"],
        ["texture_u", "texture_v"],
        ["texture_s", "texture_t"],
    ]
    .iter()
    .find_map(|[u, v]| Some([index_of(&[u])?, index_of(&[v])?]));
    let reserve = data.reservable(element.count, element.properties.len());
    mesh.positions.reserve(reserve);
    let mut normals = normal.map(|_| Vec::with_capacity(reserve));
    let mut uvs = uv.map(|_| Vec::with_capacity(reserve));
    let mut values = vec![0.0f64; element.properties.len()];
    for _ in 0..element.count {
        for (value, property) in values.iter_mut().zip(&element.properties) {
            *value = match property {
                Property::Scalar { kind, .. } => data.number(*kind, "vertex")?,
                Property::List { count, item, .. } => {
                    let n = data.list_length(*count, "vertex")?;
                    for _ in 0..n {
                        data.number(*item, "vertex")?;
                    }
                    0.0
                }
            };
        }
        mesh.positions.push([values[x], values[y], values[z]]);
        if let (Some(list), Some([a, b, c])) = (&mut normals, normal) {
            list.push([values[a], values[b], values[c]]);
        }
        if let (Some(list), Some([u, v])) = (&mut uvs, uv) {
            list.push([values[u], values[v]]);
        }
    }
    mesh.normals = normals;
    mesh.uvs = uvs;
    Ok(())
}

fn read_faces(
    data: &mut Data,
    element: &Element,
    vertices: usize,
    mesh: &mut PlyMesh,
) -> Result<(), PlyError> {
    let Some(indices) = element.properties.iter().position(|p| {
        matches!(p, Property::List { name, .. } if name == "vertex_indices" || name == "vertex_index")
    }) else {
        return Err(text_error(
            element.line,
            1,
            "element face needs a list property vertex_indices (or vertex_index)",
        ));
    };
    if let Property::List { item, .. } = &element.properties[indices]
        && !item.is_integer()
    {
        return Err(text_error(
            element.line,
            1,
            "face vertex indices must have an integer type",
        ));
    }
    mesh.triangles
        .reserve(data.reservable(element.count, element.properties.len()));
    let mut face = Vec::new();
    for f in 0..element.count {
        for (i, property) in element.properties.iter().enumerate() {
            match property {
                Property::Scalar { kind, .. } => {
                    data.number(*kind, "face")?;
                }
                Property::List { count, item, .. } => {
                    let at = data.location();
                    let n = data.list_length(*count, "face")?;
                    if i != indices {
                        for _ in 0..n {
                            data.number(*item, "face")?;
                        }
                        continue;
                    }
                    if n < 3 {
                        return Err(PlyError {
                            at,
                            message: format!("face {f} has {n} vertices: a face needs at least 3"),
                        });
                    }
                    face.clear();
                    for _ in 0..n {
                        let at = data.location();
                        let v = data.number(*item, "face")?;
                        if !(v >= 0.0 && (v as usize) < vertices) {
                            return Err(PlyError {
                                at,
                                message: format!(
                                    "face {f}: vertex index {v} is out of range (the file has {vertices} vertices)"
                                ),
                            });
                        }
                        face.push(v as u32);
                    }
                    for k in 1..face.len() - 1 {
                        mesh.triangles.push([face[0], face[k], face[k + 1]]);
                    }
                }
            }
        }
    }
    Ok(())
}

/// The data section, read value by value.
enum Data<'a> {
    Text(TextData<'a>),
    Binary {
        bytes: &'a [u8],
        at: usize,
        big_endian: bool,
    },
}

impl Data<'_> {
    /// Where the next value starts.
    fn location(&mut self) -> Location {
        match self {
            Data::Text(t) => {
                t.skip_space();
                t.location()
            }
            Data::Binary { at, .. } => Location::Byte(*at),
        }
    }

    /// How many of `count` records of `fields` values to reserve room for: no more than
    /// the data left could hold, so a lying header cannot make the reader allocate.
    fn reservable(&self, count: u64, fields: usize) -> usize {
        let left = match self {
            Data::Text(t) => t.bytes.len() - t.at,
            Data::Binary { bytes, at, .. } => bytes.len() - at,
        };
        // A value takes at least one byte (binary) or two (a digit and a space).
        (count as usize).min(left / fields.max(1))
    }

    /// The next value, of type `kind`, as f64 (every PLY scalar is exact in f64).
    fn number(&mut self, kind: Scalar, element: &str) -> Result<f64, PlyError> {
        match self {
            Data::Text(t) => t.number(kind, element),
            Data::Binary {
                bytes,
                at,
                big_endian,
            } => {
                let size = kind.size();
                let Some(raw) = bytes.get(*at..*at + size) else {
                    return Err(PlyError {
                        at: Location::Byte(*at),
                        message: format!(
                            "the file ends inside element {element}: the header promises more data than the file holds"
                        ),
                    });
                };
                *at += size;
                let mut b = [0u8; 8];
                b[..size].copy_from_slice(raw);
                if *big_endian {
                    b[..size].reverse();
                }
                Ok(match kind {
                    Scalar::I8 => b[0] as i8 as f64,
                    Scalar::U8 => b[0] as f64,
                    Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
                    Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
                    Scalar::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    Scalar::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    Scalar::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    Scalar::F64 => f64::from_le_bytes(b),
                })
            }
        }
    }

    /// A list's length: a non-negative whole number.
    fn list_length(&mut self, kind: Scalar, element: &str) -> Result<u64, PlyError> {
        let at = self.location();
        let n = self.number(kind, element)?;
        if n < 0.0 {
            return Err(PlyError {
                at,
                message: format!("a list in element {element} has a negative length {n}"),
            });
        }
        Ok(n as u64)
    }
}

/// ASCII data: whitespace-separated numbers, with their line and column kept for errors.
struct TextData<'a> {
    bytes: &'a [u8],
    at: usize,
    line: usize,
    line_start: usize,
}

impl<'a> TextData<'a> {
    fn new(bytes: &'a [u8], start: usize) -> TextData<'a> {
        let line = bytes[..start].iter().filter(|&&b| b == b'\n').count() + 1;
        TextData {
            bytes,
            at: start,
            line,
            line_start: start,
        }
    }

    fn location(&self) -> Location {
        Location::Text {
            line: self.line,
            column: self.at - self.line_start + 1,
        }
    }

    fn skip_space(&mut self) {
        while let Some(&b) = self.bytes.get(self.at) {
            if !b.is_ascii_whitespace() {
                break;
            }
            self.at += 1;
            if b == b'\n' {
                self.line += 1;
                self.line_start = self.at;
            }
        }
    }

    fn number(&mut self, kind: Scalar, element: &str) -> Result<f64, PlyError> {
        self.skip_space();
        let here = self.location();
        let start = self.at;
        while self
            .bytes
            .get(self.at)
            .is_some_and(|b| !b.is_ascii_whitespace())
        {
            self.at += 1;
        }
        if start == self.at {
            return Err(PlyError {
                at: here,
                message: format!(
                    "the file ends inside element {element}: the header promises more data than the file holds"
                ),
            });
        }
        let word = String::from_utf8_lossy(&self.bytes[start..self.at]);
        // A `float` is an f32 however it is written, so an ASCII file and a binary one of
        // the same mesh read the same.
        let value = match kind {
            Scalar::F64 => word.parse::<f64>().ok(),
            Scalar::F32 => word.parse::<f32>().ok().map(f64::from),
            _ => word.parse::<i64>().ok().map(|v| v as f64),
        };
        let in_range = |v: f64| match kind {
            Scalar::I8 => (-128.0..=127.0).contains(&v),
            Scalar::U8 => (0.0..=255.0).contains(&v),
            Scalar::I16 => (-32768.0..=32767.0).contains(&v),
            Scalar::U16 => (0.0..=65535.0).contains(&v),
            Scalar::I32 => (-2147483648.0..=2147483647.0).contains(&v),
            Scalar::U32 => (0.0..=4294967295.0).contains(&v),
            Scalar::F32 | Scalar::F64 => true,
        };
        match value {
            Some(v) if in_range(v) => Ok(v),
            _ => Err(PlyError {
                at: here,
                message: format!(
                    "element {element}: expected {}, got {word:?}",
                    match kind {
                        Scalar::F32 | Scalar::F64 => "a number".to_string(),
                        k => format!("a whole number that fits its type ({k:?})"),
                    }
                ),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CUBE_HEADER: &str = "ply\nformat ascii 1.0\ncomment a unit cube\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\nelement face 6\nproperty list uchar int vertex_indices\nend_header\n";
    const CUBE_DATA: &str = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 2 3 7 6\n4 1 2 6 5\n4 0 4 7 3\n";

    fn cube() -> String {
        format!("{CUBE_HEADER}{CUBE_DATA}")
    }

    #[test]
    fn ascii_quads_fan_into_triangles() {
        let mesh = parse(cube().as_bytes()).unwrap();
        assert_eq!(mesh.positions.len(), 8);
        assert_eq!(mesh.positions[6], [1.0, 1.0, 1.0]);
        assert_eq!(mesh.triangles.len(), 12);
        assert_eq!(&mesh.triangles[..2], &[[0, 3, 2], [0, 2, 1]]);
        assert_eq!(mesh.normals, None);
        assert_eq!(mesh.uvs, None);
    }

    /// The same mesh written in each encoding by a writer independent of the reader.
    fn binary(mesh: &PlyMesh, big_endian: bool) -> Vec<u8> {
        let mut out = format!(
            "ply\nformat {} 1.0\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty float s\nproperty float t\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
            if big_endian {
                "binary_big_endian"
            } else {
                "binary_little_endian"
            },
            mesh.positions.len(),
            mesh.triangles.len()
        )
        .into_bytes();
        let mut put = |b: &[u8]| {
            let mut b = b.to_vec();
            if big_endian {
                b.reverse();
            }
            out.extend_from_slice(&b);
        };
        for (i, p) in mesh.positions.iter().enumerate() {
            for c in p {
                put(&c.to_le_bytes());
            }
            for c in mesh.normals.as_ref().unwrap()[i] {
                put(&(c as f32).to_le_bytes());
            }
            for c in mesh.uvs.as_ref().unwrap()[i] {
                put(&(c as f32).to_le_bytes());
            }
        }
        for t in &mesh.triangles {
            put(&[3u8]);
            for i in t {
                put(&i.to_le_bytes());
            }
        }
        out
    }

    #[test]
    fn ascii_and_both_binary_encodings_give_the_same_mesh() {
        let ascii = "ply\r\nformat ascii 1.0\r\nelement vertex 4\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\nproperty float nx\r\nproperty float ny\r\nproperty float nz\r\nproperty float s\r\nproperty float t\r\nelement face 2\r\nproperty list uchar uint vertex_indices\r\nend_header\r\n\
            0.1 -2.5 1e-7 0 0 1 0 0\r\n1.25 0 3 0 0.6 0.8 1 0\r\n1 1 0 0 1 0 1 1\r\n0 1 0 1 0 0 0 1\r\n3 0 1 2\r\n3 0 2 3\r\n";
        let from_ascii = parse(ascii.as_bytes()).unwrap();
        assert_eq!(from_ascii.positions[0], [0.1, -2.5, 1e-7]);
        assert_eq!(from_ascii.normals.as_ref().unwrap()[1][1], 0.6f32 as f64);
        assert_eq!(from_ascii.uvs.as_ref().unwrap()[2], [1.0, 1.0]);
        assert_eq!(from_ascii.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        for big_endian in [false, true] {
            let from_binary = parse(&binary(&from_ascii, big_endian)).unwrap();
            assert_eq!(from_binary, from_ascii, "big endian: {big_endian}");
        }
    }

    #[test]
    fn other_elements_and_list_properties_are_read_past() {
        let text = "ply\nformat ascii 1.0\nelement material 1\nproperty list uchar float weights\nelement vertex 3\nproperty list uchar int tags\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty uchar flags\nproperty list uchar int vertex_indices\nproperty list uchar float extra\nend_header\n\
            2 0.5 0.5\n0 0 0 0\n1 7 1 0 0\n2 7 8 0 1 0\n9 3 0 1 2 1 4.5\n";
        let mesh = parse(text.as_bytes()).unwrap();
        assert_eq!(
            mesh.positions,
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        );
        assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
    }

    /// Each broken file fails with its own message at its own place.
    #[test]
    fn bad_files_fail_with_where_and_what() {
        let cube = cube();
        let cases: Vec<(String, &str, &str)> = vec![
            ("obj\n".into(), "1:1", "not a PLY file"),
            ("ply\nformat ascii 2.0\n".into(), "2:14", "version 1.0"),
            ("ply\nformat utf8 1.0\nend_header\n".into(), "2:8", "format utf8"),
            ("ply\nformat ascii 1.0\nelement vertex 3\n".into(), "4:1", "without `end_header`"),
            ("ply\nelement vertex 0\nend_header\n".into(), "2:1", "no `format` line"),
            (
                "ply\nformat ascii 1.0\nelement vertex 1\nproperty float32x x\nend_header\n".into(),
                "4:10",
                "unknown type \"float32x\"",
            ),
            (
                "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n".into(),
                "3:1",
                "needs scalar properties x, y and z",
            ),
            (
                "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n".into(),
                "3:1",
                "comes before element vertex",
            ),
            (
                "ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\nend_header\n".into(),
                "4:15",
                "count type must be an integer",
            ),
            (
                "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nfoo\nend_header\n".into(),
                "5:1",
                "unknown header line \"foo\"",
            ),
            // The header promises 8 vertices, the data holds 7.
            (
                format!(
                    "{}{}",
                    CUBE_HEADER.replace("element face 6", "element face 0"),
                    CUBE_DATA.lines().take(7).map(|l| format!("{l}\n")).collect::<String>()
                ),
                "18:1",
                "the file ends inside element vertex",
            ),
            (cube.replace("4 0 4 7 3", "4 0 4 9 3"), "24:7", "vertex index 9 is out of range"),
            (cube.replace("4 0 4 7 3", "4 0 4 -1 3"), "24:7", "vertex index -1 is out of range"),
            (cube.replace("4 0 4 7 3", "2 0 4"), "24:1", "face 5 has 2 vertices"),
            (cube.replace("1 1 1\n", "1 x 1\n"), "17:3", "expected a number, got \"x\""),
            (cube.replace("4 1 2 6 5", "256 1 2 6 5"), "23:1", "fits its type"),
        ];
        for (text, at, message) in cases {
            let e = parse(text.as_bytes()).expect_err(&text);
            let shown = e.to_string();
            assert!(
                shown.starts_with(&format!("{at}: ")) && shown.contains(message),
                "expected {at}: …{message}…, got {shown}\n--- input ---\n{text}"
            );
        }
    }

    #[test]
    fn truncated_binary_data_is_located_by_byte() {
        let mesh = parse(cube().as_bytes()).unwrap();
        let full = PlyMesh {
            normals: Some(vec![[0.0; 3]; 8]),
            uvs: Some(vec![[0.0; 2]; 8]),
            ..mesh
        };
        let bytes = binary(&full, false);
        let header_end = bytes
            .windows(11)
            .position(|w| w == b"end_header\n")
            .unwrap()
            + 11;
        let cut = &bytes[..header_end + 100];
        let e = parse(cut).unwrap_err();
        // Each vertex is 3 doubles and 5 floats (44 bytes): the cut at data byte 100 falls
        // in vertex 2 (from byte 88), in its y (bytes 96..104).
        assert_eq!(e.at, Location::Byte(header_end + 88 + 8), "{e}");
        assert!(e.message.contains("ends inside element vertex"), "{e}");
    }

    #[test]
    fn a_header_promising_billions_allocates_nothing_and_fails_at_the_end() {
        let text = "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0";
        let e = parse(text.as_bytes()).unwrap_err();
        assert!(e.message.contains("ends inside element vertex"), "{e}");
    }
}
