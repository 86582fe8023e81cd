//! glTF 2.0 meshes (`.gltf` with its buffers, or `.glb`) through the `gltf` crate, which
//! parses and validates the document and reads its accessors. What is read: the default
//! scene's node tree (or the first scene's) with each node's transform composed down the
//! tree, every triangle primitive (lists, strips and fans) with its normals and first
//! texture coordinates, and each primitive's metallic-roughness material mapped onto
//! prism's Phong material with its base colour texture (docs/scene-format.md gives the
//! mapping).

use super::Material;
use super::image::MipLevel;
use glam::{DAffine3, DMat4, Vec3};
use gltf::mesh::Mode;

/// One primitive of the file, in the file's units: vertices as they are stored, placed by
/// the composed transform of its node.
pub struct GltfPrimitive {
    /// Node space to the file's scene space (the transforms from the root down).
    pub placement: DAffine3,
    /// Flat x y z.
    pub positions: Vec<f64>,
    /// Flat x y z per vertex, or empty.
    pub normals: Vec<f64>,
    /// Flat u v per vertex with v up (as OBJ's `vt`; glTF's v grows downwards), or empty.
    pub texcoords: Vec<f64>,
    /// Vertex-index triples.
    pub triangles: Vec<u32>,
    /// Index into [`GltfMeshes::materials`]; None: the glTF default material.
    pub material: Option<usize>,
    /// The node that places it, the file's mesh it belongs to, and how many nodes of the
    /// scene use that mesh.
    pub node: usize,
    pub mesh: usize,
    pub mesh_uses: usize,
    /// Its place among its mesh's triangle primitives (the first is 0).
    pub index_in_mesh: usize,
}

pub struct GltfMeshes {
    pub primitives: Vec<GltfPrimitive>,
    /// The file's materials in file order, mapped onto prism's (their textures not yet
    /// attached: see `base_colour_images`).
    pub materials: Vec<Material>,
    /// Per material, the index into `images` of its base colour texture's image.
    pub base_colour_images: Vec<Option<usize>>,
    /// Per material, its normal texture's image and `scale`.
    pub normal_images: Vec<Option<(usize, f32)>>,
    /// The file's images that base colour textures use, decoded to RGBA8 (others: None).
    pub images: Vec<Option<MipLevel>>,
    /// What was left out that a user would miss (textures read through other texture
    /// coordinate sets, ...).
    pub notes: Vec<String>,
    /// Primitives of points or lines, left out.
    pub skipped_primitives: usize,
    /// The bytes of the buffers (for the scene's content hash).
    pub buffer_bytes: Vec<Vec<u8>>,
}

/// Node trees deeper than this are refused: glTF forbids cycles, and a file that has one
/// anyway must not recurse forever.
const MAX_NODE_DEPTH: usize = 256;

/// Reads the file whose bytes are `bytes` (buffers it names by relative URI are read from
/// `dir`). Errors are the crate's (they name the JSON path that is wrong) or ours.
pub fn read(bytes: &[u8], dir: &std::path::Path) -> Result<GltfMeshes, String> {
    let gltf::Gltf { document, blob } = gltf::Gltf::from_slice(bytes).map_err(|e| e.to_string())?;
    let buffers = gltf::import_buffers(&document, Some(dir), blob).map_err(|e| e.to_string())?;
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or("the file has no scene")?;
    let mut notes = Vec::new();
    let base_colour_images: Vec<Option<usize>> = document
        .materials()
        .map(|m| {
            let info = m.pbr_metallic_roughness().base_color_texture()?;
            if info.tex_coord() != 0 {
                notes.push(format!(
                    "materials[{}]: the base colour texture reads TEXCOORD_{}, and prism reads TEXCOORD_0 only: left out",
                    m.index().unwrap_or(0),
                    info.tex_coord()
                ));
                return None;
            }
            Some(info.texture().source().index())
        })
        .collect();
    let normal_images: Vec<Option<(usize, f32)>> = document
        .materials()
        .map(|m| {
            let info = m.normal_texture()?;
            if info.tex_coord() != 0 {
                notes.push(format!(
                    "materials[{}]: the normal texture reads TEXCOORD_{}, and prism reads TEXCOORD_0 only: left out",
                    m.index().unwrap_or(0),
                    info.tex_coord()
                ));
                return None;
            }
            Some((info.texture().source().index(), info.scale()))
        })
        .collect();
    let used = |i: usize| {
        base_colour_images.contains(&Some(i)) || normal_images.iter().flatten().any(|n| n.0 == i)
    };
    let images = if (0..document.images().count()).any(used) {
        let decoded =
            gltf::import_images(&document, Some(dir), &buffers).map_err(|e| e.to_string())?;
        decoded
            .into_iter()
            .enumerate()
            .map(|(i, data)| {
                used(i)
                    .then(|| rgba8(data).map_err(|e| format!("images[{i}]: {e}")))
                    .transpose()
            })
            .collect::<Result<Vec<_>, String>>()?
    } else {
        Vec::new()
    };
    let mut out = GltfMeshes {
        primitives: Vec::new(),
        materials: document.materials().map(|m| material(&m)).collect(),
        base_colour_images,
        normal_images,
        images,
        notes,
        skipped_primitives: 0,
        buffer_bytes: Vec::new(),
    };
    // How many nodes name each mesh: a mesh named more than once can be instanced.
    let mut node_uses = std::collections::HashMap::<usize, usize>::new();
    for (node, placement_matrix) in placed_nodes(&scene)? {
        if let Some(mesh) = node.mesh() {
            *node_uses.entry(mesh.index()).or_default() += 1;
            let placement = DAffine3::from_mat4(placement_matrix);
            for primitive in mesh.primitives() {
                let what = format!("meshes[{}].primitives[{}]", mesh.index(), primitive.index());
                let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
                let Some(positions) = reader.read_positions() else {
                    return Err(format!("{what}: has no POSITION attribute"));
                };
                let positions: Vec<f64> = positions.flatten().map(f64::from).collect();
                let vertex_count = positions.len() / 3;
                let normals: Vec<f64> = reader
                    .read_normals()
                    .map(|n| n.flatten().map(f64::from).collect())
                    .unwrap_or_default();
                let texcoords: Vec<f64> = reader
                    .read_tex_coords(0)
                    .map(|t| {
                        t.into_f32()
                            .flat_map(|[u, v]| [f64::from(u), 1.0 - f64::from(v)])
                            .collect()
                    })
                    .unwrap_or_default();
                let indices: Vec<u32> = match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..vertex_count as u32).collect(),
                };
                let triangles = match primitive.mode() {
                    Mode::Triangles => indices[..indices.len() / 3 * 3].to_vec(),
                    // glTF 2.0 §3.7.2.1: strip triangle i is (v_i, v_i+1+i%2, v_i+2−i%2),
                    // fan triangle i is (v_i+1, v_i+2, v_0).
                    Mode::TriangleStrip => (0..indices.len().saturating_sub(2))
                        .flat_map(|i| {
                            let odd = i % 2;
                            [indices[i], indices[i + 1 + odd], indices[i + 2 - odd]]
                        })
                        .collect(),
                    Mode::TriangleFan => (1..indices.len().saturating_sub(1))
                        .flat_map(|i| [indices[i], indices[i + 1], indices[0]])
                        .collect(),
                    Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => {
                        out.skipped_primitives += 1;
                        continue;
                    }
                };
                let triangle_primitives = out
                    .primitives
                    .iter()
                    .rev()
                    .take_while(|q| q.node == node.index())
                    .count();
                out.primitives.push(GltfPrimitive {
                    placement,
                    positions,
                    normals,
                    texcoords,
                    triangles,
                    material: primitive.material().index(),
                    node: node.index(),
                    mesh: mesh.index(),
                    mesh_uses: 0,
                    index_in_mesh: triangle_primitives,
                });
            }
        }
    }
    for p in &mut out.primitives {
        p.mesh_uses = node_uses[&p.mesh];
    }
    out.buffer_bytes = buffers.into_iter().map(|b| b.0).collect();
    Ok(out)
}

/// A decoded glTF image as RGBA8 texels (16-bit channels keep their high byte).
fn rgba8(data: gltf::image::Data) -> Result<MipLevel, String> {
    use gltf::image::Format;
    let channels = match data.format {
        Format::R8 => 1,
        Format::R8G8 => 2,
        Format::R8G8B8 => 3,
        Format::R8G8B8A8 => 4,
        Format::R16 => 1,
        Format::R16G16 => 2,
        Format::R16G16B16 => 3,
        Format::R16G16B16A16 => 4,
        Format::R32G32B32FLOAT | Format::R32G32B32A32FLOAT => {
            return Err("a floating-point image; base colour textures are PNG or JPEG".into());
        }
    };
    let wide = matches!(
        data.format,
        Format::R16 | Format::R16G16 | Format::R16G16B16 | Format::R16G16B16A16
    );
    // Little-endian u16 samples: the high byte is the second of each pair.
    let bytes: Vec<u8> = if wide {
        data.pixels.chunks_exact(2).map(|p| p[1]).collect()
    } else {
        data.pixels
    };
    let texels = bytes
        .chunks_exact(channels)
        .map(|c| match *c {
            [v] => [v, v, v, 255],
            [v, a] => [v, v, v, a],
            [r, g, b] => [r, g, b, 255],
            [r, g, b, a] => [r, g, b, a],
            _ => unreachable!("1 to 4 channels"),
        })
        .collect::<Vec<_>>();
    if texels.len() != data.width as usize * data.height as usize {
        return Err("its pixel data does not match its size".into());
    }
    Ok(MipLevel {
        width: data.width,
        height: data.height,
        texels,
    })
}

/// A metallic-roughness material as a Phong one: diffuse = base × (1 − metallic),
/// specular = mix(0.04, base, metallic), shininess 2/α² − 2 for α = roughness² (the
/// Phong exponent of the Beckmann lobe of that width: Walter et al., "Microfacet Models
/// for Refraction through Rough Surfaces", EGSR 2007), a metal's mirror reflection its
/// base colour, the base alpha where the material blends, and the emissive factor times
/// `KHR_materials_emissive_strength` as its emission.
fn material(m: &gltf::Material) -> Material {
    let pbr = m.pbr_metallic_roughness();
    let [r, g, b, a] = pbr.base_color_factor();
    let base = Vec3::new(r, g, b).clamp(Vec3::ZERO, Vec3::ONE);
    let metallic = pbr.metallic_factor().clamp(0.0, 1.0);
    let roughness = pbr.roughness_factor().clamp(0.0, 1.0);
    let alpha_width = (roughness * roughness).max(1e-3);
    let diffuse = base * (1.0 - metallic);
    Material {
        diffuse,
        ambient: diffuse,
        specular: Vec3::splat(0.04).lerp(base, metallic),
        shininess: (2.0 / (alpha_width * alpha_width) - 2.0).clamp(0.0, 1e4),
        reflectivity: base * metallic,
        alpha: match m.alpha_mode() {
            gltf::material::AlphaMode::Blend => a.clamp(0.0, 1.0),
            _ => 1.0,
        },
        emission: Vec3::from(m.emissive_factor()).max(Vec3::ZERO)
            * m.emissive_strength().unwrap_or(1.0).clamp(0.0, 1e6),
        ..Material::default()
    }
}

/// A glTF file's camera as prism's camera needs it: where it is and how it is turned in the
/// file's scene space, and its vertical field of view.
pub struct GltfCamera {
    pub position: glam::DVec3,
    /// The camera's −z and +y (glTF cameras look down their −z, +y up).
    pub forward: glam::DVec3,
    pub up: glam::DVec3,
    pub yfov_deg: f64,
}

/// The first perspective camera the default scene's node tree places (depth first, in file
/// order); an error naming what is missing where it has none.
pub fn read_camera(bytes: &[u8]) -> Result<GltfCamera, String> {
    let gltf::Gltf { document, .. } = gltf::Gltf::from_slice(bytes).map_err(|e| e.to_string())?;
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or("the file has no scene")?;
    let mut orthographic = false;
    for (node, world) in placed_nodes(&scene)? {
        if let Some(camera) = node.camera() {
            match camera.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    let at = DAffine3::from_mat4(world);
                    return Ok(GltfCamera {
                        position: at.translation,
                        forward: at.transform_vector3(-glam::DVec3::Z).normalize(),
                        up: at.transform_vector3(glam::DVec3::Y).normalize(),
                        yfov_deg: f64::from(p.yfov()).to_degrees(),
                    });
                }
                gltf::camera::Projection::Orthographic(_) => orthographic = true,
            }
        }
    }
    Err(if orthographic {
        "its cameras are orthographic, and prism's camera is perspective".into()
    } else {
        "no node of its scene has a camera".into()
    })
}

/// Every node of `scene`'s tree, depth first in file order, with its transform composed
/// from the root (the file's scene space from the node's).
fn placed_nodes<'a>(scene: &gltf::Scene<'a>) -> Result<Vec<(gltf::Node<'a>, DMat4)>, String> {
    let mut out = Vec::new();
    let mut stack: Vec<(gltf::Node, DMat4, usize)> =
        scene.nodes().map(|n| (n, DMat4::IDENTITY, 0)).collect();
    stack.reverse();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth >= MAX_NODE_DEPTH {
            return Err(format!(
                "nodes[{}]: the node tree is deeper than {MAX_NODE_DEPTH} (a cycle?)",
                node.index()
            ));
        }
        let local = DMat4::from_cols_array_2d(&node.transform().matrix().map(|c| c.map(f64::from)));
        let world = parent * local;
        let children: Vec<_> = node.children().map(|c| (c, world, depth + 1)).collect();
        stack.extend(children.into_iter().rev());
        out.push((node, world));
    }
    Ok(out)
}
