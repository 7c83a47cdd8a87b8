//! A texture holding one texel per slot, copied from a storage buffer of the same values, for
//! the kernels that read it at a different slot in every invocation: the grid's candidates'
//! positions and its buckets' run starts, and the lists' ids by slot. The bits are the
//! buffer's own. Kernels read it as a read-only storage texture (`texture_storage_2d<F,
//! read>`, a format WebGPU guarantees for it). On hardware that is a plain load. On the
//! software driver (llvmpipe) it is one vector gather written in line, where a storage-buffer
//! load at a different index in each lane is a loop over the lanes that moves each component
//! through the stack (perf put half of the grid's search on those reloads), and a sampled
//! texture's `textureLoad` calls a shared texel fetch that works out the mip level of every
//! lane (a third of the grid's count pass). Slot `s` is texel `(s mod 2^k, s / 2^k)`, `k`
//! being [`SLOT_TEXTURE_ROW_BITS`], which the shader prelude's `slot_texel` computes alike.

use crate::error::Error;
use crate::gpu::context::GpuContext;
use crate::gpu::shader::SLOT_TEXTURE_ROW_BITS;

/// One texel per slot, in rows of `2^SLOT_TEXTURE_ROW_BITS`, the last row partly filled.
pub struct SlotTexture {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    format: wgpu::TextureFormat,
    slots: u32,
}

impl SlotTexture {
    /// Texels a row.
    pub const ROW: u32 = 1 << SLOT_TEXTURE_ROW_BITS;

    /// A texture of `format` for `slots` slots (one texel at the least), or an error naming
    /// `finder` when the device's 2D textures have too few rows for them.
    pub fn new(
        context: &GpuContext,
        finder: &str,
        label: &str,
        format: wgpu::TextureFormat,
        slots: u32,
    ) -> Result<Self, Error> {
        let rows = slots.max(1).div_ceil(Self::ROW);
        let limit = context.limits.max_texture_dimension_2d;
        if rows > limit {
            return Err(Error::Finder {
                finder: finder.into(),
                reason: format!(
                    "{slots} particles need a texture of {rows} rows of {}, more than the adapter's 2D texture limit of {limit}",
                    Self::ROW
                ),
            });
        }
        let texture = context.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: Self::ROW,
                height: rows,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::COPY_DST
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        Ok(Self {
            texture,
            view,
            format,
            slots,
        })
    }

    /// The layout entry of a texture of `format` at `binding`, read by compute shaders as a
    /// read-only storage texture of that format (`texture_storage_2d<rgba32float, read>`,
    /// `texture_storage_2d<r32uint, read>`).
    pub fn layout_entry_of(
        binding: u32,
        format: wgpu::TextureFormat,
    ) -> wgpu::BindGroupLayoutEntry {
        wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::StorageTexture {
                access: wgpu::StorageTextureAccess::ReadOnly,
                format,
                view_dimension: wgpu::TextureViewDimension::D2,
            },
            count: None,
        }
    }

    /// The texture itself (tests read it back).
    pub fn texture(&self) -> &wgpu::Texture {
        &self.texture
    }

    /// The bind-group entry of this texture at `binding`.
    pub fn entry(&self, binding: u32) -> wgpu::BindGroupEntry<'_> {
        wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::TextureView(&self.view),
        }
    }

    /// Records the copy of the first slots' values of `buffer` (one texel's bytes a slot)
    /// into the texture: the whole rows in one copy, the last row's slots in another.
    pub fn encode_copy(&self, encoder: &mut wgpu::CommandEncoder, buffer: &wgpu::Buffer) {
        let texel = self
            .format
            .block_copy_size(None)
            .expect("an uncompressed colour format");
        let row_bytes = Self::ROW * texel;
        let whole_rows = self.slots / Self::ROW;
        let rest = self.slots % Self::ROW;
        let copy = |encoder: &mut wgpu::CommandEncoder, first_row: u32, width: u32, rows: u32| {
            encoder.copy_buffer_to_texture(
                wgpu::TexelCopyBufferInfo {
                    buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: first_row as u64 * row_bytes as u64,
                        bytes_per_row: Some(row_bytes),
                        rows_per_image: Some(rows),
                    },
                },
                wgpu::TexelCopyTextureInfo {
                    texture: &self.texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: 0,
                        y: first_row,
                        z: 0,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d {
                    width,
                    height: rows,
                    depth_or_array_layers: 1,
                },
            );
        };
        if whole_rows > 0 {
            copy(encoder, 0, Self::ROW, whole_rows);
        }
        if rest > 0 {
            copy(encoder, whole_rows, rest, 1);
        }
    }
}
