//! Textures on the GPU: each of a mesh's textures as an sRGB texture with
//! the CPU's own mipmap levels (the same bytes, so both paths filter the same
//! texels), one repeating trilinear sampler, and the mesh's triangles
//! grouped by texture so that each group is one draw.

use meshlight_shading::{Texture, TextureSet};

/// Group 2 of the mesh pipelines: a texture and its sampler.
pub(crate) struct TextureBinding {
    pub(crate) layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    /// For draws without a texture (the pipeline layout has the group).
    empty: wgpu::BindGroup,
}

impl TextureBinding {
    pub(crate) fn new(device: &wgpu::Device) -> TextureBinding {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("texture"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("texture"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            address_mode_w: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        // A 1 by 1 texture whose contents are never read: no untextured
        // entry point samples.
        let blank = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("no texture"),
            size: wgpu::Extent3d {
                width: 1,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let view = blank.create_view(&wgpu::TextureViewDescriptor::default());
        let empty = bind(device, &layout, &view, &sampler);
        TextureBinding {
            layout,
            sampler,
            empty,
        }
    }

    /// The group for draws without a texture.
    pub(crate) fn empty(&self) -> &wgpu::BindGroup {
        &self.empty
    }

    /// The group for a texture.
    pub(crate) fn group(&self, device: &wgpu::Device, view: &wgpu::TextureView) -> wgpu::BindGroup {
        bind(device, &self.layout, view, &self.sampler)
    }
}

fn bind(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    view: &wgpu::TextureView,
    sampler: &wgpu::Sampler,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("texture"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
        ],
    })
}

/// Uploads a texture with its mipmap levels. A level 0 larger than the
/// device takes starts the chain at the first level that fits (the GPU then
/// samples a coarser image than the CPU does).
pub(crate) fn upload(device: &wgpu::Device, queue: &wgpu::Queue, t: &Texture) -> wgpu::TextureView {
    let max = device.limits().max_texture_dimension_2d;
    let first = t
        .levels
        .iter()
        .position(|l| l.width <= max && l.height <= max)
        .unwrap_or(t.levels.len() - 1);
    let levels = &t.levels[first..];
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(&t.name),
        size: wgpu::Extent3d {
            width: levels[0].width,
            height: levels[0].height,
            depth_or_array_layers: 1,
        },
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (k, l) in levels.iter().enumerate() {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: k as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(&l.texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * l.width),
                rows_per_image: Some(l.height),
            },
            wgpu::Extent3d {
                width: l.width,
                height: l.height,
                depth_or_array_layers: 1,
            },
        );
    }
    texture.create_view(&wgpu::TextureViewDescriptor::default())
}

/// The mesh's triangles grouped by texture: the order to upload them in
/// (new position to original triangle; `None` when it is the original) and
/// the groups as runs of that order (first triangle, end, texture).
/// Triangles past the set's per-triangle list (a ground plane after the
/// mesh) keep their place at the end, untextured.
pub(crate) fn groups(set: &TextureSet, triangles: usize) -> (Option<Vec<u32>>, Vec<Run>) {
    let Some(per) = &set.per_triangle else {
        return (
            None,
            vec![Run {
                first: 0,
                end: triangles as u32,
                texture: Some(0),
            }],
        );
    };
    let n = per.len().min(triangles);
    let key = |t: usize| set.index_of(t).map_or(u32::MAX, |k| k);
    let mut order: Vec<u32> = (0..n as u32).collect();
    // Stable: within a texture, the file's order.
    order.sort_by_key(|&t| key(t as usize));
    order.extend(n as u32..triangles as u32);
    let mut runs: Vec<Run> = Vec::new();
    for (at, &t) in order.iter().enumerate() {
        let texture = if (t as usize) < n {
            set.index_of(t as usize)
        } else {
            None
        };
        match runs.last_mut() {
            Some(r) if r.texture == texture => r.end = at as u32 + 1,
            _ => runs.push(Run {
                first: at as u32,
                end: at as u32 + 1,
                texture,
            }),
        }
    }
    let identity = order.iter().enumerate().all(|(i, &t)| i as u32 == t);
    ((!identity).then_some(order), runs)
}

/// A run of triangles drawn with one texture (or none).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Run {
    /// Its first triangle, in upload order.
    pub(crate) first: u32,
    /// One past its last.
    pub(crate) end: u32,
    /// Its texture's index in the set, or none.
    pub(crate) texture: Option<u32>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(per: Option<Vec<u32>>) -> TextureSet {
        let t = Texture::new("t", 1, 1, &[255; 4], false).unwrap();
        TextureSet {
            textures: vec![t.clone(), t],
            per_triangle: per,
        }
    }

    #[test]
    fn triangles_are_grouped_by_texture_and_the_ground_stays_last() {
        let n = TextureSet::NONE;
        // Five mesh triangles, then two of a ground.
        let (order, runs) = groups(&set(Some(vec![1, n, 0, 1, 0])), 7);
        assert_eq!(order, Some(vec![2, 4, 0, 3, 1, 5, 6]));
        let got: Vec<(u32, u32, Option<u32>)> =
            runs.iter().map(|r| (r.first, r.end, r.texture)).collect();
        assert_eq!(got, vec![(0, 2, Some(0)), (2, 4, Some(1)), (4, 7, None)]);
    }

    #[test]
    fn one_texture_for_all_keeps_the_order() {
        let (order, runs) = groups(&set(None), 3);
        assert_eq!(order, None);
        assert_eq!(runs.len(), 1);
        let (order, _) = groups(&set(Some(vec![0, 0, 0])), 3);
        assert_eq!(order, None);
    }
}
