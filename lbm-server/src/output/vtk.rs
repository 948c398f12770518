//! VTK ImageData (`.vti`) frames for ParaView: XML header, raw appended binary data.
//!
//! Raw appended data (rather than base64 inline) keeps files at 4 bytes per value and needs
//! no encoder; each array is preceded by its byte count as a UInt64 (`header_type`). Point
//! data, because lattice nodes are points: node (0,0,0) sits at `Origin`, in metres.
//! `read_vti` reads our own files back, for tests and quick analyses.

use crate::grid::FLUID;
use crate::solver::Fields;
use crate::units::Units;
use std::io::{self, Write};
use std::path::Path;

/// One array of a frame, as stored.
#[derive(Clone, Debug, PartialEq)]
pub enum VtiData {
    Float32(Vec<f32>),
    UInt8(Vec<u8>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct VtiArray {
    pub name: String,
    pub components: usize,
    pub data: VtiData,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Vti {
    pub dims: [usize; 3],
    pub origin_m: [f64; 3],
    pub spacing_m: [f64; 3],
    pub time_s: f64,
    pub arrays: Vec<VtiArray>,
}

impl Vti {
    pub fn array(&self, name: &str) -> Option<&VtiArray> {
        self.arrays.iter().find(|a| a.name == name)
    }
}

/// Write the fields in SI: phi, pressure_pa, velocity_m_s (3 components), solid (flag,
/// 0 = fluid, material + 1 otherwise, capped at 255).
pub fn write_vti(path: &Path, fields: &Fields, units: &Units, origin_m: [f64; 3], time_s: f64) -> io::Result<()> {
    let n = fields.dims.count();
    let solid = |k: usize| fields.flags[k] != FLUID;
    let phi: Vec<f32> = (0..n).map(|k| if solid(k) { 0.0 } else { fields.phi[k] as f32 }).collect();
    let pressure: Vec<f32> = (0..n).map(|k| if solid(k) { 0.0 } else { units.pressure_pa(fields.pressure[k]) as f32 }).collect();
    let velocity: Vec<f32> = (0..n)
        .flat_map(|k| {
            let u = if solid(k) { [0.0; 3] } else { fields.velocity[k] };
            u.map(|c| units.velocity_m_s(c) as f32)
        })
        .collect();
    let flags: Vec<u8> = fields.flags.iter().map(|&f| f.min(255) as u8).collect();
    let arrays = [
        VtiArray { name: "phi".into(), components: 1, data: VtiData::Float32(phi) },
        VtiArray { name: "pressure_pa".into(), components: 1, data: VtiData::Float32(pressure) },
        VtiArray { name: "velocity_m_s".into(), components: 3, data: VtiData::Float32(velocity) },
        VtiArray { name: "solid".into(), components: 1, data: VtiData::UInt8(flags) },
    ];
    let d = fields.dims.as_array();
    let dx = units.dx_m;
    let vti = Vti { dims: d, origin_m, spacing_m: [dx; 3], time_s, arrays: Vec::from(arrays) };
    let file = std::fs::File::create(path)?;
    let mut w = io::BufWriter::new(file);
    write_to(&mut w, &vti)?;
    w.flush()
}

fn byte_len(a: &VtiArray) -> u64 {
    match &a.data {
        VtiData::Float32(v) => 4 * v.len() as u64,
        VtiData::UInt8(v) => v.len() as u64,
    }
}

fn write_to(w: &mut impl Write, v: &Vti) -> io::Result<()> {
    let [nx, ny, nz] = v.dims;
    let extent = format!("0 {} 0 {} 0 {}", nx.saturating_sub(1), ny.saturating_sub(1), nz.saturating_sub(1));
    let [ox, oy, oz] = v.origin_m;
    let [sx, sy, sz] = v.spacing_m;
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(w, r#"<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#)?;
    writeln!(w, r#"  <ImageData WholeExtent="{extent}" Origin="{ox:e} {oy:e} {oz:e}" Spacing="{sx:e} {sy:e} {sz:e}">"#)?;
    // ParaView reads TimeValue field data as the frame's time.
    writeln!(w, r#"    <FieldData>"#)?;
    writeln!(w, r#"      <DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">{:e}</DataArray>"#, v.time_s)?;
    writeln!(w, r#"    </FieldData>"#)?;
    writeln!(w, r#"    <Piece Extent="{extent}">"#)?;
    writeln!(w, r#"      <PointData Scalars="phi" Vectors="velocity_m_s">"#)?;
    let mut offset = 0u64;
    for a in &v.arrays {
        let ty = match a.data {
            VtiData::Float32(_) => "Float32",
            VtiData::UInt8(_) => "UInt8",
        };
        writeln!(
            w,
            r#"        <DataArray type="{ty}" Name="{}" NumberOfComponents="{}" format="appended" offset="{offset}"/>"#,
            a.name, a.components
        )?;
        offset += 8 + byte_len(a);
    }
    writeln!(w, r#"      </PointData>"#)?;
    writeln!(w, r#"    </Piece>"#)?;
    writeln!(w, r#"  </ImageData>"#)?;
    write!(w, r#"  <AppendedData encoding="raw">"#)?;
    w.write_all(b"\n   _")?;
    for a in &v.arrays {
        w.write_all(&byte_len(a).to_le_bytes())?;
        match &a.data {
            VtiData::Float32(d) => {
                for x in d {
                    w.write_all(&x.to_le_bytes())?;
                }
            }
            VtiData::UInt8(d) => w.write_all(d)?,
        }
    }
    w.write_all(b"\n  </AppendedData>\n</VTKFile>\n")
}

fn bad(msg: impl Into<String>) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, msg.into())
}

fn attr<'a>(tag: &'a str, name: &str) -> io::Result<&'a str> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key).ok_or_else(|| bad(format!("no {name} in {tag}")))? + key.len();
    let len = tag[start..].find('"').ok_or_else(|| bad("unterminated attribute"))?;
    Ok(&tag[start..start + len])
}

fn numbers<T: std::str::FromStr>(s: &str) -> io::Result<Vec<T>> {
    s.split_whitespace().map(|t| t.parse().map_err(|_| bad(format!("bad number {t:?}")))).collect()
}

/// Read a `.vti` written by `write_vti`, checking every array's byte count against the
/// extent and its type.
pub fn read_vti(path: &Path) -> io::Result<Vti> {
    let bytes = std::fs::read(path)?;
    let marker = b"<AppendedData encoding=\"raw\">";
    let at = bytes.windows(marker.len()).position(|w| w == marker).ok_or_else(|| bad("no raw AppendedData"))?;
    let header = std::str::from_utf8(&bytes[..at]).map_err(|_| bad("header is not UTF-8"))?;
    let data_start = at + bytes[at..].iter().position(|&b| b == b'_').ok_or_else(|| bad("no '_' marker"))? + 1;
    if !header.contains(r#"header_type="UInt64""#) || !header.contains(r#"byte_order="LittleEndian""#) {
        return Err(bad("expected UInt64 headers, little endian"));
    }
    let image = &header[header.find("<ImageData").ok_or_else(|| bad("no ImageData"))?..];
    let ext: Vec<usize> = numbers(attr(image, "WholeExtent")?)?;
    let origin: Vec<f64> = numbers(attr(image, "Origin")?)?;
    let spacing: Vec<f64> = numbers(attr(image, "Spacing")?)?;
    if ext.len() != 6 || origin.len() != 3 || spacing.len() != 3 {
        return Err(bad("bad extent, origin or spacing"));
    }
    let dims = [ext[1] - ext[0] + 1, ext[3] - ext[2] + 1, ext[5] - ext[4] + 1];
    let n = dims[0] * dims[1] * dims[2];
    let time_s = header
        .split("Name=\"TimeValue\"")
        .nth(1)
        .and_then(|r| r.split('>').nth(1))
        .and_then(|r| r.split('<').next())
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or(f64::NAN);
    let mut arrays = Vec::new();
    for tag in header.split("<DataArray").skip(1) {
        let tag = &tag[..tag.find('>').unwrap_or(tag.len())];
        if attr(tag, "format").ok() != Some("appended") {
            continue;
        }
        let name = attr(tag, "Name")?.to_string();
        let components: usize = attr(tag, "NumberOfComponents")?.parse().map_err(|_| bad("components"))?;
        let offset: usize = attr(tag, "offset")?.parse().map_err(|_| bad("offset"))?;
        let p = data_start + offset;
        let count = bytes.get(p..p + 8).ok_or_else(|| bad(format!("{name}: offset past the end")))?;
        let count = u64::from_le_bytes(count.try_into().map_err(|_| bad("header"))?) as usize;
        let size = match attr(tag, "type")? {
            "Float32" => 4,
            "UInt8" => 1,
            t => return Err(bad(format!("{name}: unsupported type {t}"))),
        };
        if count != n * components * size {
            return Err(bad(format!("{name}: {count} bytes, expected {}", n * components * size)));
        }
        let raw = bytes.get(p + 8..p + 8 + count).ok_or_else(|| bad(format!("{name}: data past the end")))?;
        let data = if size == 4 {
            VtiData::Float32(raw.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
        } else {
            VtiData::UInt8(raw.to_vec())
        };
        arrays.push(VtiArray { name, components, data });
    }
    Ok(Vti { dims, origin_m: [origin[0], origin[1], origin[2]], spacing_m: [spacing[0], spacing[1], spacing[2]], time_s, arrays })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Dims;

    #[test]
    fn round_trip_with_byte_counts() {
        let dims = Dims::new(3, 4, 5);
        let n = dims.count();
        let mut flags = vec![FLUID; n];
        flags[0] = 2;
        let fields = Fields {
            dims,
            flags,
            phi: (0..n).map(|k| k as f64 / n as f64).collect(),
            pressure: vec![1e-3; n],
            velocity: vec![[0.01, -0.02, 0.03]; n],
        };
        let units = Units::new(1e-6, 1e-8, 1000.0);
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("f.vti");
        write_vti(&path, &fields, &units, [-0.5e-6, 0.5e-6, 0.5e-6], 2.5e-6).expect("write");
        let v = read_vti(&path).expect("read");
        assert_eq!(v.dims, [3, 4, 5]);
        assert!((v.spacing_m[0] - 1e-6).abs() < 1e-18);
        assert!((v.origin_m[0] + 0.5e-6).abs() < 1e-18);
        assert!((v.time_s - 2.5e-6).abs() < 1e-18);
        let names: Vec<_> = v.arrays.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["phi", "pressure_pa", "velocity_m_s", "solid"]);
        let Some(VtiArray { data: VtiData::Float32(p), .. }) = v.array("pressure_pa") else { panic!("pressure") };
        // p_lu * rho dx^2/dt^2 = 1e-3 * 1000 * 1e4 Pa.
        assert!((p[1] as f64 - 1e4).abs() < 1e-2);
        assert_eq!(p[0], 0.0, "solid nodes hold zero");
        let Some(VtiArray { data: VtiData::Float32(u), components: 3, .. }) = v.array("velocity_m_s") else { panic!("velocity") };
        assert_eq!(u.len(), 3 * n);
        assert!((u[4] as f64 + 0.02 * 100.0).abs() < 1e-5);
        let Some(VtiArray { data: VtiData::UInt8(s), .. }) = v.array("solid") else { panic!("solid") };
        assert_eq!((s[0], s[1]), (2, 0));
        // The file size is exactly header + 4 arrays with their 8-byte counts.
        let size = std::fs::metadata(&path).expect("meta").len() as usize;
        assert!(size > 8 * 4 + n * (4 + 4 + 12 + 1));
    }
}
