//! Meshes from OBJ/MTL files (through tobj) and PLY files (`ply.rs`), placed in render
//! space, with degenerate triangles dropped.

use super::image::{ColorSpace, Image};
use super::{
    FadeKind, ImageSampling, Material, Mesh, NormalMap, Texture, TextureFilter, TextureKind,
};
use crate::error::{Error, Result};
use crate::hash::StableHasher;
use glam::{DAffine3, DVec3, Vec3};
use std::cell::RefCell;
use std::io::Read;
use std::path::{Path, PathBuf};

/// A mesh as loaded, plus what was dropped on the way.
pub struct LoadedMesh {
    pub mesh: Mesh,
    /// Triangles with zero area or non-finite vertices.
    pub dropped: usize,
    /// What loaded but may not be what was meant (a missing MTL file).
    pub warnings: Vec<String>,
    /// Parts the file itself repeats (a glTF mesh named by several nodes), each held once
    /// in its own space with its placements in the file's: the caller makes them mesh
    /// instances. `mesh` may then be empty.
    pub instanced: Vec<InstancedPart>,
}

/// A mesh the file places more than once.
pub struct InstancedPart {
    pub mesh: Mesh,
    /// The file's space from the part's, once per use.
    pub placements: Vec<DAffine3>,
}

/// Loads the OBJ, PLY or glTF file `path` and places it with `render_from_object`. An OBJ's
/// MTL materials (a glTF file's materials and their images) are appended to `materials`
/// (`images`) unless `override_material` is given (a PLY file has none: its faces get
/// `override_material` or the default). With `allow_instances`, what the file itself
/// repeats comes back as [`InstancedPart`]s. The bytes of every file read go into
/// `content` as they are read.
#[allow(clippy::too_many_arguments)]
pub fn load_mesh(
    path: &Path,
    render_from_object: &DAffine3,
    smooth: bool,
    allow_instances: bool,
    override_material: Option<u32>,
    materials: &mut Vec<Material>,
    images: &mut Vec<Image>,
    content: &mut StableHasher,
) -> Result<LoadedMesh> {
    // Open it ourselves first: tobj's OpenFileFailed says nothing about why.
    std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let builder = MeshBuilder::new(path, render_from_object, smooth);
    match extension.as_str() {
        "obj" => load_obj(path, builder, override_material, materials, content),
        "ply" => load_ply(path, builder, override_material.unwrap_or(0), content),
        "gltf" | "glb" => {
            let model = GltfMaterials {
                override_material,
                materials,
                images,
            };
            load_gltf(
                path,
                builder,
                model,
                allow_instances.then_some(smooth),
                content,
            )
        }
        _ => Err(asset_error(
            path,
            format!(
                "{} meshes are not read: prism reads Wavefront OBJ (.obj), PLY (.ply) and glTF 2.0 (.gltf, .glb) files",
                if extension.is_empty() {
                    "extension-less".to_string()
                } else {
                    format!(".{extension}")
                }
            ),
        )),
    }
}

/// A PLY file: one model, one material.
fn load_ply(
    path: &Path,
    mut builder: MeshBuilder,
    material: u32,
    content: &mut StableHasher,
) -> Result<LoadedMesh> {
    let bytes = read_hashed(path, content)?;
    let ply = super::ply::parse(&bytes).map_err(|e| asset_error(path, e.to_string()))?;
    builder.add(&Model {
        placement: DAffine3::IDENTITY,
        positions: ply.positions.as_flattened(),
        normals: ply.normals.as_deref().unwrap_or_default().as_flattened(),
        texcoords: ply.uvs.as_deref().unwrap_or_default().as_flattened(),
        triangles: ply.triangles.as_flattened(),
        material,
    })?;
    builder.finish("the PLY file has no faces (`element face`)", Vec::new())
}

/// Where a glTF file's materials go: the scene's lists, unless the object gives its own.
struct GltfMaterials<'a> {
    override_material: Option<u32>,
    materials: &'a mut Vec<Material>,
    images: &'a mut Vec<Image>,
}

/// A glTF file: its default scene's primitives, placed by their nodes, with the file's
/// materials (and their base colour textures) unless the object gives its own.
/// With `instances` (Some(smooth)), a mesh that several nodes name is built once in its
/// own space, and its nodes' placements kept for mesh instances.
fn load_gltf(
    path: &Path,
    mut builder: MeshBuilder,
    target: GltfMaterials,
    instances: Option<bool>,
    content: &mut StableHasher,
) -> Result<LoadedMesh> {
    let GltfMaterials {
        override_material,
        materials,
        images,
    } = target;
    let bytes = read_hashed(path, content)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    // The crate's accessor reads index into buffers; malformed data must become an error
    // about the file, never a crash.
    let read = std::panic::catch_unwind(|| super::gltf::read(&bytes, dir))
        .unwrap_or_else(|_| Err("the glTF reader failed on malformed data in this file".into()));
    let gltf =
        read.map_err(|message| asset_error(path, format!("not a valid glTF 2.0 file: {message}")))?;
    for buffer in &gltf.buffer_bytes {
        content.write_field(buffer);
    }
    let first_material = materials.len() as u32;
    if override_material.is_none() {
        for level in gltf.images.iter().flatten() {
            content.write_field(level.texels.as_flattened());
        }
        // Each image once per colour space it is read in: base colour textures as sRGB,
        // normal textures as data (glTF §3.9.2, §3.9.3).
        let mut made: Vec<((usize, ColorSpace), usize)> = Vec::new();
        let mut image = |i: usize, space: ColorSpace| -> Result<Option<usize>> {
            if let Some(&(_, k)) = made.iter().find(|(key, _)| *key == (i, space)) {
                return Ok(Some(k));
            }
            let Some(Some(level)) = gltf.images.get(i) else {
                return Ok(None);
            };
            let name = PathBuf::from(format!("{}#images[{i}]", path.display()));
            images.push(Image::from_level(&name, level.clone(), space, None)?);
            made.push(((i, space), images.len() - 1));
            Ok(Some(images.len() - 1))
        };
        for (k, m) in gltf.materials.iter().enumerate() {
            let mut m = m.clone();
            if let Some(i) = gltf.base_colour_images[k] {
                let factor = m.diffuse;
                m.texture = image(i, ColorSpace::Srgb)?.map(|i| image_texture(i, factor));
            }
            if let Some((i, scale)) = gltf.normal_images[k] {
                m.normal_map = image(i, ColorSpace::Linear)?.map(|i| NormalMap {
                    texture: image_texture(i, Vec3::ONE),
                    strength: scale.clamp(0.0, 10.0),
                });
            }
            materials.push(m);
        }
    }
    // Per repeated mesh: its builder (in the mesh's own space, filled from the first node
    // that names it), that node, and every naming node's placement.
    let mut parts: Vec<(usize, MeshBuilder, usize, Vec<DAffine3>)> = Vec::new();
    for p in &gltf.primitives {
        let model = Model {
            placement: p.placement,
            positions: &p.positions,
            normals: &p.normals,
            texcoords: &p.texcoords,
            triangles: &p.triangles,
            material: override_material
                .or_else(|| p.material.map(|i| first_material + i as u32))
                .unwrap_or(0),
        };
        let Some(smooth) = instances.filter(|_| p.mesh_uses > 1) else {
            builder.add(&model)?;
            continue;
        };
        let k = match parts.iter().position(|(mesh, ..)| *mesh == p.mesh) {
            Some(k) => k,
            None => {
                let own_space = MeshBuilder::new(path, &DAffine3::IDENTITY, smooth);
                parts.push((p.mesh, own_space, p.node, Vec::new()));
                parts.len() - 1
            }
        };
        let (_, part, first_node, placements) = &mut parts[k];
        if p.node == *first_node {
            part.add(&Model {
                placement: DAffine3::IDENTITY,
                ..model
            })?;
        }
        // One placement per node (its first primitive), however many primitives it has. An
        // instance needs an inverse: a singular node (a zero scale) shows nothing anyway.
        let det = p.placement.matrix3.determinant();
        if p.index_in_mesh == 0 && det.is_finite() && det.abs() > 1e-300 {
            placements.push(p.placement);
        }
    }
    let mut warnings: Vec<String> = gltf
        .notes
        .iter()
        .map(|n| format!("{}: {n}", path.display()))
        .collect();
    if gltf.skipped_primitives > 0 {
        warnings.push(format!(
            "{}: {} primitives of points or lines left out (prism renders triangles)",
            path.display(),
            gltf.skipped_primitives
        ));
    }
    let instanced = parts
        .into_iter()
        .filter(|(.., placements)| !placements.is_empty())
        .map(|(_, part, _, placements)| {
            let built = part.finish("the glTF mesh has no triangles", Vec::new())?;
            builder.dropped += built.dropped * placements.len();
            Ok(InstancedPart {
                mesh: built.mesh,
                placements,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    if builder.mesh.triangles.is_empty() && !instanced.is_empty() {
        return Ok(LoadedMesh {
            mesh: Mesh::default(),
            dropped: builder.dropped,
            warnings,
            instanced,
        });
    }
    let mut loaded = builder.finish("the glTF file has no triangles", warnings)?;
    loaded.instanced = instanced;
    Ok(loaded)
}

/// A glTF texture: the image's texel times `factor` (for a base colour texture the
/// material's diffuse, base colour factor × (1 − metallic)), read through TEXCOORD_0,
/// trilinear.
fn image_texture(image: usize, factor: Vec3) -> Texture {
    Texture {
        kind: TextureKind::Image,
        color: factor,
        uv_transform: Texture::uv_transform([1.0, 1.0], 0.0, [0.0, 0.0]),
        frequency: 1.0,
        noise_frequency: 1.0,
        noise_amplitude: 1.0,
        octaves: 4,
        fade: FadeKind::Cubic,
        seed: 0,
        image: Some(ImageSampling {
            image,
            filter: TextureFilter::Trilinear,
        }),
    }
}

/// An OBJ file and its MTL files.
fn load_obj(
    path: &Path,
    mut builder: MeshBuilder,
    override_material: Option<u32>,
    materials: &mut Vec<Material>,
    content: &mut StableHasher,
) -> Result<LoadedMesh> {
    let mut warnings = Vec::new();
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let not_an_obj = |e: tobj::LoadError| asset_error(path, format!("not a valid OBJ file: {e}"));
    // Read as tobj::load_obj reads (its errors included), but through our hands, so the
    // bytes parsed are the bytes hashed.
    let bytes = read_like_tobj(path).map_err(not_an_obj)?;
    content.write_field(&bytes);
    check_mtl_colours(path, &bytes)?;
    let mtl_bytes = RefCell::new(Vec::new());
    let dir = path.parent().unwrap_or(Path::new(""));
    let load_mtl = |name: &Path| {
        let bytes = read_like_tobj(&dir.join(name))?;
        let parsed = tobj::load_mtl_buf(&mut bytes.as_slice());
        mtl_bytes.borrow_mut().push(bytes);
        parsed
    };
    // tobj panics on some malformed input (found by tests/fuzz.rs); a panic there must
    // become an error about the file, never a crash.
    let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut bytes.as_slice(), &options, load_mtl)
    }))
    .map_err(|_| {
        asset_error(
            path,
            "the OBJ/MTL reader failed on malformed data in this file or its MTL".into(),
        )
    })?;
    for mtl in mtl_bytes.into_inner() {
        content.write_field(&mtl);
    }
    let (models, mtl) = loaded.map_err(not_an_obj)?;

    // MTL materials map onto ours; a missing MTL only matters when no material is given.
    let mut mtl_ids = Vec::new();
    if override_material.is_none() {
        match mtl {
            Ok(list) => {
                for m in &list {
                    mtl_ids.push(materials.len() as u32);
                    materials.push(from_mtl(m));
                }
            }
            Err(tobj::LoadError::OpenFileFailed) => warnings.push(format!(
                "{}: its MTL file could not be opened; its faces get the default material",
                path.display()
            )),
            Err(e) => return Err(asset_error(path, format!("its MTL file is invalid: {e}"))),
        }
    }

    for model in &models {
        let m = &model.mesh;
        builder.add(&Model {
            placement: DAffine3::IDENTITY,
            positions: &m.positions,
            normals: &m.normals,
            texcoords: &m.texcoords,
            triangles: &m.indices,
            material: override_material
                .or_else(|| m.material_id.and_then(|id| mtl_ids.get(id).copied()))
                .unwrap_or(0),
        })?;
    }
    builder.finish("the OBJ file has no faces (`f` lines)", warnings)
}

/// An error about the mesh file `path`.
fn asset_error(path: &Path, message: String) -> Error {
    Error::Asset {
        path: path.to_path_buf(),
        message,
    }
}

/// The bytes of `path`, written into `content` as they are read.
fn read_hashed(path: &Path, content: &mut StableHasher) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    content.write_field(&bytes);
    Ok(bytes)
}

/// One model as a reader gives it: flat x y z positions, normals (none, or one per vertex),
/// u v texture coordinates (none, or one per vertex; v up, as OBJ's `vt`) and vertex-index
/// triples, in a space that `placement` maps to the file's object space.
struct Model<'a> {
    placement: DAffine3,
    positions: &'a [f64],
    normals: &'a [f64],
    texcoords: &'a [f64],
    triangles: &'a [u32],
    material: u32,
}

/// A mesh put together from a file's models, placed in render space, checked as it goes:
/// non-finite vertices and texture coordinates and indices out of range are errors,
/// zero-area triangles are dropped and counted.
struct MeshBuilder<'p> {
    path: &'p Path,
    render_from_object: DAffine3,
    normal_from_object: glam::DMat3,
    mesh: Mesh,
    normals: Vec<Vec3>,
    all_have_normals: bool,
    uvs: Vec<glam::Vec2>,
    all_have_uvs: bool,
    dropped: usize,
}

impl<'p> MeshBuilder<'p> {
    /// Vertex normals are kept only with `smooth`.
    fn new(path: &'p Path, render_from_object: &DAffine3, smooth: bool) -> MeshBuilder<'p> {
        MeshBuilder {
            path,
            render_from_object: *render_from_object,
            normal_from_object: render_from_object.matrix3.inverse().transpose(),
            mesh: Mesh::default(),
            normals: Vec::new(),
            all_have_normals: smooth,
            uvs: Vec::new(),
            all_have_uvs: true,
            dropped: 0,
        }
    }

    fn add(&mut self, m: &Model) -> Result<()> {
        // Identity placements (OBJ, PLY) keep the loader's transform bit for bit.
        let (render_from_model, normal_from_model) = if m.placement == DAffine3::IDENTITY {
            (self.render_from_object, self.normal_from_object)
        } else {
            let t = self.render_from_object * m.placement;
            (t, t.matrix3.inverse().transpose())
        };
        // A mirroring placement turns the winding, and with it the geometric normal the
        // triangle's edges give, inside out; the vertex normals (inverse transpose) stay
        // outward. Swapping two vertices keeps the two on the same side.
        let mirrored = render_from_model.matrix3.determinant() < 0.0;
        let mesh = &mut self.mesh;
        let base = mesh.positions.len() as u32;
        let vertex_count = m.positions.len() / 3;
        for (i, p) in m.positions.chunks_exact(3).enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                return Err(asset_error(
                    self.path,
                    format!(
                        "vertex {} is not finite ({} {} {}): fix or remove it",
                        base as usize + i + 1,
                        p[0],
                        p[1],
                        p[2]
                    ),
                ));
            }
            let p = DVec3::new(p[0], p[1], p[2]);
            mesh.positions
                .push(render_from_model.transform_point3(p).as_vec3());
        }
        if m.normals.len() == m.positions.len() {
            for n in m.normals.chunks_exact(3) {
                let n = DVec3::new(n[0], n[1], n[2]);
                let w = (normal_from_model * n).normalize_or_zero().as_vec3();
                self.normals.push(w);
            }
        } else {
            self.all_have_normals = false;
            self.normals.resize(mesh.positions.len(), Vec3::ZERO);
        }
        if m.texcoords.len() / 2 == vertex_count {
            for t in m.texcoords.chunks_exact(2) {
                // Non-finite coordinates would reach the shader as NaN uv: refuse them here.
                if !(t[0].is_finite() && t[1].is_finite()) {
                    return Err(asset_error(
                        self.path,
                        format!(
                            "a texture coordinate is not finite ({} {}): fix or remove it",
                            t[0], t[1]
                        ),
                    ));
                }
                self.uvs
                    .push(glam::Vec2::new(t[0] as f32, 1.0 - t[1] as f32));
            }
        } else {
            self.all_have_uvs = false;
            self.uvs.resize(mesh.positions.len(), glam::Vec2::ZERO);
        }
        for f in m.triangles.chunks_exact(3) {
            if f.iter().any(|&i| i as usize >= vertex_count) {
                return Err(asset_error(
                    self.path,
                    format!(
                        "face index {} out of range (the model has {vertex_count} vertices)",
                        f.iter().max().unwrap_or(&0) + 1
                    ),
                ));
            }
            let tri = match mirrored {
                false => [base + f[0], base + f[1], base + f[2]],
                true => [base + f[0], base + f[2], base + f[1]],
            };
            let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
            let area2 = (b - a).cross(c - a).length_squared();
            if !(area2 > 0.0 && area2.is_finite()) {
                self.dropped += 1;
                continue;
            }
            mesh.triangles.push(tri);
            mesh.materials.push(m.material);
        }
        Ok(())
    }

    /// The mesh, or an error (`no_faces` where the file had none) when no triangle is left.
    fn finish(self, no_faces: &str, warnings: Vec<String>) -> Result<LoadedMesh> {
        let mut mesh = self.mesh;
        if mesh.triangles.is_empty() {
            return Err(asset_error(
                self.path,
                if self.dropped > 0 {
                    format!(
                        "all {} faces are degenerate (zero area or non-finite vertices)",
                        self.dropped
                    )
                } else {
                    no_faces.to_string()
                },
            ));
        }
        let normals_usable = self.all_have_normals
            && mesh
                .triangles
                .iter()
                .flatten()
                .all(|&i| self.normals[i as usize].length_squared() > 0.5);
        if normals_usable {
            mesh.normals = Some(self.normals);
        }
        if self.all_have_uvs {
            mesh.uvs = Some(self.uvs);
        }
        Ok(LoadedMesh {
            instanced: Vec::new(),
            mesh,
            dropped: self.dropped,
            warnings,
        })
    }
}

/// A file's bytes with the errors tobj's own readers give: OpenFileFailed where it cannot
/// be opened (a missing MTL is a warning, not an error), ReadError where it cannot be read.
fn read_like_tobj(path: &Path) -> std::result::Result<Vec<u8>, tobj::LoadError> {
    let mut file = std::fs::File::open(path).map_err(|_| tobj::LoadError::OpenFileFailed)?;
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes)
        .map_err(|_| tobj::LoadError::ReadError)?;
    Ok(bytes)
}

/// Colour lines (Ka/Kd/Ks/Ke/Tf) of the MTL files an OBJ (whose bytes are `obj_bytes`)
/// names need three numbers: tobj panics on fewer, and a message with the line is better
/// than its failure anyway.
fn check_mtl_colours(obj: &Path, obj_bytes: &[u8]) -> Result<()> {
    // Bytes, not strings: tobj also reads files that are not valid UTF-8 (cargo fuzz found
    // the MTL crash behind an OBJ with stray bytes).
    let text = String::from_utf8_lossy(obj_bytes);
    let dir = obj.parent().unwrap_or(Path::new("."));
    for lib in text
        .lines()
        .filter_map(|l| l.trim().strip_prefix("mtllib "))
    {
        let mtl = dir.join(lib.trim());
        if mtl.is_dir() {
            return Err(Error::Asset {
                path: mtl,
                message: format!(
                    "named by `mtllib` in {}, is a folder; expected an .mtl file",
                    obj.display()
                ),
            });
        }
        let Ok(mtl_bytes) = std::fs::read(&mtl) else {
            continue;
        };
        let mtl_text = String::from_utf8_lossy(&mtl_bytes);
        for (n, line) in mtl_text.lines().enumerate() {
            let mut words = line.split_whitespace();
            if let Some(key @ ("Ka" | "Kd" | "Ks" | "Ke" | "Tf")) = words.next() {
                let numbers: Vec<f64> = words.take(3).filter_map(|w| w.parse().ok()).collect();
                if numbers.len() < 3 {
                    return Err(Error::Asset {
                        path: mtl.clone(),
                        message: format!("line {}: `{key}` needs three numbers (r g b)", n + 1),
                    });
                }
                let limit = super::MAX_SAMPLE_VALUE;
                if let Some(x) = numbers.iter().find(|x| !x.is_finite() || x.abs() > limit) {
                    return Err(Error::Asset {
                        path: mtl.clone(),
                        message: format!(
                            "line {}: `{key}` {} is past ±{limit:e}, the brightest value a sample may carry in f32",
                            n + 1,
                            super::load::figure(*x)
                        ),
                    });
                }
            }
        }
    }
    Ok(())
}

/// MTL Kd/Ks/Ns/Ni/d onto the Phong material.
fn from_mtl(m: &tobj::Material) -> Material {
    let d = Material::default();
    // tobj reads f64 (its use_f64 feature, for far-off vertices); colours are f32 here.
    let colour = |c: [f64; 3]| DVec3::from_array(c).as_vec3();
    let diffuse = m.diffuse.map_or(d.diffuse, colour);
    let finite_or = |x: Option<f64>, default: f32, lo: f32, hi: f32| {
        x.filter(|v| v.is_finite())
            .map_or(default, |v| (v as f32).clamp(lo, hi))
    };
    Material {
        diffuse: diffuse.max(Vec3::ZERO),
        specular: m.specular.map_or(d.specular, colour).max(Vec3::ZERO),
        shininess: finite_or(m.shininess, d.shininess, 0.0, 1e4),
        ambient: diffuse.max(Vec3::ZERO),
        reflectivity: Vec3::ZERO,
        alpha: finite_or(m.dissolve, 1.0, 0.0, 1.0),
        ior: finite_or(m.optical_density, 1.0, 1e-3, 10.0),
        ..d
    }
}
