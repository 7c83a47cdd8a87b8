//! The GPU device: one wgpu adapter, chosen by `WGPU_ADAPTER_NAME` or high performance, with
//! the adapter's own limits requested (so buffers past the 128 MiB default binding size work
//! where the adapter allows them), and the helpers every pipeline uses: storage buffers,
//! explicit bind-group layouts, synchronised submits and read-backs that turn a lost device or
//! an out-of-memory into a clear error instead of a hang. It keeps every shader module, layout
//! and pipeline it has made, so a structure rebuilt for a new size compiles nothing again.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use serde::Serialize;
use wgpu::util::DeviceExt;

use super::shader::{Shader, WORKGROUP_SIZE};
use crate::error::Error;

/// What every record says of the adapter (docs/design.md contract 4).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct AdapterDescription {
    /// The adapter's name, e.g. "NVIDIA H100" or "llvmpipe (LLVM 15.0.6, 256 bits)".
    pub name: String,
    /// The backend: Vulkan, Metal, Dx12, Gl.
    pub backend: String,
    /// Discrete, integrated, virtual GPU, or CPU (a software driver).
    pub device_type: String,
    /// The driver and its version.
    pub driver: String,
    /// True for a software adapter such as llvmpipe: correctness only, never speed claims.
    pub software: bool,
}

impl AdapterDescription {
    /// One line for the start of a GPU run: name, backend, type and driver, and a warning
    /// when it is a software driver.
    pub fn summary(&self) -> String {
        let software = if self.software {
            " (a software driver: correctness only, never a GPU speed)"
        } else {
            ""
        };
        format!(
            "GPU adapter: {}, {} {}, driver {}{software}",
            self.name, self.backend, self.device_type, self.driver
        )
    }
}

/// An open device with its queue and the adapter it came from.
pub struct GpuContext {
    /// The logical device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter, for records.
    pub adapter: AdapterDescription,
    /// The limits the device was opened with (the adapter's own).
    pub limits: wgpu::Limits,
    /// Set by the device-lost callback or the first uncaptured GPU error.
    lost: Arc<Mutex<Option<String>>>,
    /// The read-back staging buffer, kept between reads and grown when a read needs more.
    staging: Mutex<Option<wgpu::Buffer>>,
    /// What the device has compiled, kept for the process's life.
    compiled: Mutex<Compiled>,
}

/// The shader modules, bind-group layouts and pipelines made so far, each under what defines it.
/// A structure is rebuilt whenever the particle count changes its layout (a new size in
/// `bench`, each cloud of a test), and compiling a pipeline is most of that rebuild's time
/// (about 150 ms a structure on the software driver, against a few ms for a search). Layouts
/// are kept too, so a kept pipeline always meets the very layout its bind groups were made for.
#[derive(Default)]
struct Compiled {
    /// By the kernel's whole source text.
    modules: HashMap<String, wgpu::ShaderModule>,
    layouts: HashMap<Vec<wgpu::BindGroupLayoutEntry>, wgpu::BindGroupLayout>,
    pipelines: HashMap<PipelineKey, wgpu::ComputePipeline>,
    /// Shader modules and pipelines compiled, each time one was.
    modules_compiled: usize,
    pipelines_compiled: usize,
}

/// What defines a compute pipeline: its module, entry point, layout and override constants
/// (each as the bits of its value).
#[derive(PartialEq, Eq, Hash)]
struct PipelineKey {
    module: wgpu::ShaderModule,
    entry_point: String,
    layout: wgpu::BindGroupLayout,
    constants: Vec<(String, u64)>,
}

static SHARED: OnceLock<Result<Arc<GpuContext>, String>> = OnceLock::new();

/// Gives the process a private runtime directory when `XDG_RUNTIME_DIR` is unset or not a
/// directory, so that the Wayland client library the Vulkan loader opens does not print
/// `error: XDG_RUNTIME_DIR is invalid or not set` on headless machines (servers, CI): the
/// compute-only instance never talks to a display, and the message reads like our failure.
///
/// # Safety
/// Changes the environment: call it while the process has one thread, first thing in `main`.
#[cfg(unix)]
pub unsafe fn quiet_display_runtime() {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
    let usable =
        std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|dir| std::path::Path::new(&dir).is_dir());
    if usable {
        return;
    }
    let user = std::fs::metadata("/proc/self").map_or(0, |m| m.uid());
    let dir = std::env::temp_dir().join(format!("neighbench-runtime-{user}"));
    let made = std::fs::DirBuilder::new()
        .mode(0o700)
        .create(&dir)
        .or_else(|error| match error.kind() {
            std::io::ErrorKind::AlreadyExists => {
                std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700))
            }
            _ => Err(error),
        });
    if made.is_ok() {
        // SAFETY: the caller runs this while the process has one thread.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

/// The adapter to open: the one whose name contains `WGPU_ADAPTER_NAME` where that is set,
/// else wgpu's high-performance choice.
async fn choose_adapter() -> Result<wgpu::Adapter, String> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    Ok(match std::env::var("WGPU_ADAPTER_NAME") {
        Ok(wanted) => {
            let wanted = wanted.to_lowercase();
            let adapters = instance.enumerate_adapters(wgpu::Backends::all()).await;
            let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
            adapters
                .into_iter()
                .find(|a| a.get_info().name.to_lowercase().contains(&wanted))
                .ok_or_else(|| {
                    format!("no GPU adapter matches WGPU_ADAPTER_NAME={wanted} (found: {names:?})")
                })?
        }
        Err(_) => instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: None,
                ..Default::default()
            })
            .await
            .map_err(|error| format!("no GPU adapter found ({error}); install a Vulkan driver, e.g. Mesa's lavapipe (mesa-vulkan-drivers)"))?,
    })
}

impl GpuContext {
    /// The process-wide context, opened on first use; the error says why there is none.
    pub fn shared() -> Result<Arc<GpuContext>, String> {
        SHARED
            .get_or_init(|| pollster::block_on(Self::open()).map(Arc::new))
            .clone()
    }

    /// A context of its own, apart from the shared one, with nothing compiled yet (for tests
    /// of what a context keeps; everything else uses [`GpuContext::shared`]).
    pub fn open_private() -> Result<GpuContext, String> {
        pollster::block_on(Self::open())
    }

    /// How many shader modules and compute pipelines this context has compiled so far.
    pub fn compiled(&self) -> (usize, usize) {
        let compiled = self.compiled.lock().unwrap();
        (compiled.modules_compiled, compiled.pipelines_compiled)
    }

    async fn open() -> Result<GpuContext, String> {
        if let Ok(wanted) = std::env::var("WGPU_BACKEND")
            && wgpu::Backends::from_comma_list(&wanted).is_empty()
        {
            return Err(format!(
                "WGPU_BACKEND={wanted} names no backend wgpu knows: use vulkan, metal, dx12 or gl (comma-separated), or unset it"
            ));
        }
        let adapter = choose_adapter().await?;
        let info = adapter.get_info();
        // A benchmark on real GPUs must not quietly fall back to a software driver.
        if info.device_type == wgpu::DeviceType::Cpu
            && std::env::var("NEIGHBENCH_REQUIRE_GPU").is_ok_and(|v| v == "hardware")
        {
            return Err(format!(
                "the adapter is {}, a software driver, and NEIGHBENCH_REQUIRE_GPU=hardware asks for a hardware GPU (is its driver installed? `vulkaninfo --summary` lists the adapters)",
                info.name
            ));
        }
        let limits = adapter.limits();
        let needed = crate::gpu::shader::STORAGE_BUFFERS_PER_STAGE;
        if limits.max_storage_buffers_per_shader_stage < needed {
            return Err(format!(
                "the GPU adapter {} allows {} storage buffers per shader stage, and neighbench's kernels bind up to {needed} (WebGPU's default is 8)",
                info.name, limits.max_storage_buffers_per_shader_stage
            ));
        }
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("neighbench"),
                required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
                required_limits: limits.clone(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|error| format!("the GPU adapter {} refused a device: {error}", info.name))?;
        let lost = Arc::new(Mutex::new(None));
        let lost_flag = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            *lost_flag.lock().unwrap() = Some(format!("{reason:?}: {message}"));
        });
        // wgpu's default handler panics; keep the first error and report it as a finder error.
        let error_flag = lost.clone();
        device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
            let mut slot = error_flag.lock().unwrap();
            if slot.is_none() {
                *slot = Some(format!("GPU error: {error}"));
            }
        }));
        Ok(GpuContext {
            adapter: AdapterDescription {
                name: info.name.clone(),
                backend: format!("{:?}", info.backend),
                device_type: format!("{:?}", info.device_type),
                driver: format!("{} {}", info.driver, info.driver_info)
                    .trim()
                    .to_string(),
                software: info.device_type == wgpu::DeviceType::Cpu,
            },
            device,
            queue,
            limits,
            lost,
            staging: Mutex::new(None),
            compiled: Mutex::new(Compiled::default()),
        })
    }

    /// Fails with a clear error when the device has been lost.
    pub fn check_alive(&self, finder: &str) -> Result<(), Error> {
        match self.lost.lock().unwrap().as_ref() {
            Some(reason) => Err(Error::Finder {
                finder: finder.into(),
                reason: format!("the GPU device failed: {reason}"),
            }),
            None => Ok(()),
        }
    }

    /// The largest storage binding of this device in bytes, or the smaller limit that
    /// `NEIGHBENCH_GPU_BINDING_LIMIT` sets to act as a smaller adapter.
    pub fn largest_binding(&self) -> u64 {
        let emulated = std::env::var("NEIGHBENCH_GPU_BINDING_LIMIT")
            .ok()
            .and_then(|v| v.trim().parse::<u64>().ok())
            .unwrap_or(u64::MAX);
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
            .min(emulated)
    }

    /// Checks that `bytes` fits one storage binding of this device (or the smaller limit that
    /// `NEIGHBENCH_GPU_BINDING_LIMIT`, in bytes, sets to act as a smaller adapter).
    pub fn check_binding_size(&self, finder: &str, what: &str, bytes: u64) -> Result<(), Error> {
        let limit = self.largest_binding();
        if bytes > limit {
            return Err(Error::Finder {
                finder: finder.into(),
                reason: format!(
                    "{what} needs {bytes} bytes, more than the adapter's largest storage binding ({limit} bytes)"
                ),
            });
        }
        Ok(())
    }

    /// A storage buffer initialised with `contents` (at least 4 bytes, as bindings require).
    pub fn storage_buffer<T: bytemuck::Pod>(&self, label: &str, contents: &[T]) -> wgpu::Buffer {
        let bytes: &[u8] = bytemuck::cast_slice(contents);
        let padding = [0u8; 16];
        let bytes = if bytes.is_empty() {
            &padding[..]
        } else {
            bytes
        };
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// A zeroed storage buffer of `count` elements of `T`.
    pub fn zeroed_buffer<T: bytemuck::Pod>(&self, label: &str, count: usize) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: (count.max(1) * size_of::<T>()).max(16) as u64,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// A uniform buffer holding `value`.
    pub fn uniform_buffer<T: bytemuck::Pod>(&self, label: &str, value: &T) -> wgpu::Buffer {
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::bytes_of(value),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// Compiles a kernel: the shared prelude, its libraries, then its own file; a kernel
    /// compiled before is the module made then.
    pub fn shader(&self, shader: &Shader) -> wgpu::ShaderModule {
        let source = shader.source();
        let mut compiled = self.compiled.lock().unwrap();
        if let Some(module) = compiled.modules.get(&source) {
            return module.clone();
        }
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(shader.file),
                source: wgpu::ShaderSource::Wgsl(source.as_str().into()),
            });
        compiled.modules_compiled += 1;
        compiled.modules.insert(source, module.clone());
        module
    }

    /// The bind-group layout of exactly `entries`; the same entries give the same layout
    /// (`label` names the first one made).
    pub fn bind_group_layout(
        &self,
        label: &str,
        entries: &[wgpu::BindGroupLayoutEntry],
    ) -> wgpu::BindGroupLayout {
        let mut compiled = self.compiled.lock().unwrap();
        if let Some(layout) = compiled.layouts.get(entries) {
            return layout.clone();
        }
        let layout = self
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries,
            });
        compiled.layouts.insert(entries.to_vec(), layout.clone());
        layout
    }

    /// A bind group binding each listed buffer whole at its binding index.
    pub fn bind_buffers(
        &self,
        label: &str,
        layout: &wgpu::BindGroupLayout,
        buffers: &[(u32, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        self.bind_buffers_and(label, layout, buffers, Vec::new())
    }

    /// [`Self::bind_buffers`], with `others` (textures, as `SlotTexture::entry` gives them)
    /// after the buffers.
    pub fn bind_buffers_and(
        &self,
        label: &str,
        layout: &wgpu::BindGroupLayout,
        buffers: &[(u32, &wgpu::Buffer)],
        others: Vec<wgpu::BindGroupEntry>,
    ) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .map(|(binding, buffer)| wgpu::BindGroupEntry {
                binding: *binding,
                resource: buffer.as_entire_binding(),
            })
            .chain(others)
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout,
            entries: &entries,
        })
    }

    /// The pipeline of `entry_point` of `module` and its bind group: the uniform at its binding,
    /// then each storage buffer `(binding, buffer, read_only)`, in a layout of exactly those.
    pub fn entry_pass(
        &self,
        module: &wgpu::ShaderModule,
        entry_point: &str,
        uniform: (u32, &wgpu::Buffer),
        storage: &[(u32, &wgpu::Buffer, bool)],
    ) -> (wgpu::ComputePipeline, wgpu::BindGroup) {
        let mut entries = vec![uniform_entry(uniform.0)];
        entries.extend(
            storage
                .iter()
                .map(|&(binding, _, read_only)| storage_entry(binding, read_only)),
        );
        let layout = self.bind_group_layout(entry_point, &entries);
        let mut bound = vec![uniform];
        bound.extend(
            storage
                .iter()
                .map(|&(binding, buffer, _)| (binding, buffer)),
        );
        (
            self.compute_pipeline(entry_point, module, entry_point, &layout, &[]),
            self.bind_buffers(entry_point, &layout, &bound),
        )
    }

    /// A compute pipeline for `entry_point` with an explicit layout and override constants;
    /// one made before from the same four is that pipeline (`label` names the first one made).
    pub fn compute_pipeline(
        &self,
        label: &str,
        module: &wgpu::ShaderModule,
        entry_point: &str,
        layout: &wgpu::BindGroupLayout,
        constants: &[(&str, f64)],
    ) -> wgpu::ComputePipeline {
        let key = PipelineKey {
            module: module.clone(),
            entry_point: entry_point.to_string(),
            layout: layout.clone(),
            constants: constants
                .iter()
                .map(|&(name, value)| (name.to_string(), value.to_bits()))
                .collect(),
        };
        if let Some(pipeline) = self.compiled.lock().unwrap().pipelines.get(&key) {
            return pipeline.clone();
        }
        let pipeline_layout = self
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &[Some(layout)],
                immediate_size: 0,
            });
        let pipeline = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                module,
                entry_point: Some(entry_point),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants,
                    zero_initialize_workgroup_memory: false,
                },
                cache: None,
            });
        let mut compiled = self.compiled.lock().unwrap();
        compiled.pipelines_compiled += 1;
        compiled.pipelines.insert(key, pipeline.clone());
        pipeline
    }

    /// Submits `encoder` and waits for the GPU; an out-of-memory or a lost device is an error.
    /// With `NEIGHBENCH_TEST_FAIL_GPU` set to `finder`'s name (tests only), fails at once, as
    /// a device lost in the middle of a run would.
    pub fn submit_and_wait(
        &self,
        finder: &str,
        encoder: wgpu::CommandEncoder,
    ) -> Result<(), Error> {
        self.submit(finder, encoder, true)
    }

    /// Submits `encoder`, waiting for the GPU only when `wait`; an out-of-memory or a lost
    /// device seen so far is an error (a pipelined step learns of a later loss at its next
    /// submission or wait). `NEIGHBENCH_TEST_FAIL_GPU` as in [`Self::submit_and_wait`].
    pub fn submit(
        &self,
        finder: &str,
        encoder: wgpu::CommandEncoder,
        wait: bool,
    ) -> Result<(), Error> {
        if std::env::var("NEIGHBENCH_TEST_FAIL_GPU").is_ok_and(|name| name == finder) {
            return Err(Error::Finder {
                finder: finder.into(),
                reason: "a GPU failure injected by NEIGHBENCH_TEST_FAIL_GPU (tests only)".into(),
            });
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        self.queue.submit([encoder.finish()]);
        let error = pollster::block_on(scope.pop());
        let poll = if wait {
            wgpu::PollType::wait_indefinitely()
        } else {
            wgpu::PollType::Poll
        };
        self.device.poll(poll).map_err(|error| Error::Finder {
            finder: finder.into(),
            reason: format!("waiting for the GPU failed: {error}"),
        })?;
        if let Some(error) = error {
            return Err(Error::Finder {
                finder: finder.into(),
                reason: format!("the GPU ran out of memory: {error}"),
            });
        }
        self.check_alive(finder)
    }

    /// The first `count` elements of a buffer of `vec4`s (positions, velocities,
    /// accelerations by slot) as 3-vectors, `w` dropped; waits for the GPU.
    pub fn read_vectors(
        &self,
        finder: &str,
        buffer: &wgpu::Buffer,
        count: usize,
    ) -> Result<Vec<[f32; 3]>, Error> {
        let raw: Vec<[f32; 4]> = self.read_buffer(finder, buffer, count)?;
        Ok(raw.into_iter().map(|[x, y, z, _]| [x, y, z]).collect())
    }

    /// Writes 3-vectors to the start of a buffer of `vec4`s, `w` zero: the twin of
    /// [`GpuContext::read_vectors`], for positions, velocities and mesh vertices.
    pub fn write_vectors(&self, buffer: &wgpu::Buffer, values: &[[f32; 3]]) {
        let padded: Vec<[f32; 4]> = values.iter().map(|&[x, y, z]| [x, y, z, 0.0]).collect();
        self.queue
            .write_buffer(buffer, 0, bytemuck::cast_slice(&padded));
    }

    /// Copies the first `count` elements of `buffer` back to the CPU (waits for the GPU),
    /// straight into the vector returned.
    pub fn read_buffer<T: bytemuck::Pod>(
        &self,
        finder: &str,
        buffer: &wgpu::Buffer,
        count: usize,
    ) -> Result<Vec<T>, Error> {
        let mut values = bytemuck::zeroed_vec::<T>(count);
        let chunk = self.read_chunk();
        self.read_into(
            finder,
            &[buffer],
            &mut [bytemuck::cast_slice_mut(&mut values)],
            chunk,
        )?;
        Ok(values)
    }

    /// The first `count` words of each buffer, in one copy and one wait, each read straight
    /// into the vector returned for it.
    pub fn read_words(
        &self,
        finder: &str,
        requests: &[(&wgpu::Buffer, usize)],
    ) -> Result<Vec<Vec<u32>>, Error> {
        let mut values: Vec<Vec<u32>> = requests
            .iter()
            .map(|&(_, count)| bytemuck::zeroed_vec(count))
            .collect();
        let buffers: Vec<&wgpu::Buffer> = requests.iter().map(|&(buffer, _)| buffer).collect();
        let mut destinations: Vec<&mut [u8]> = values
            .iter_mut()
            .map(|words| bytemuck::cast_slice_mut(words.as_mut_slice()))
            .collect();
        self.read_into(finder, &buffers, &mut destinations, self.read_chunk())?;
        Ok(values)
    }

    /// The largest staging buffer a read uses.
    fn read_chunk(&self) -> u64 {
        READ_CHUNK.min(self.limits.max_buffer_size)
    }

    /// Copies the first bytes of several buffers back to the CPU through the kept staging
    /// buffer (waits for the GPU): a record step's reads cost one copy and one wait, not one
    /// each. Sizes must be multiples of 4. Reads larger than [`READ_CHUNK`] (or the adapter's
    /// largest buffer) go in several rounds, so no read needs a staging buffer beyond it.
    pub fn read_buffers(
        &self,
        finder: &str,
        requests: &[(&wgpu::Buffer, u64)],
    ) -> Result<Vec<Vec<u8>>, Error> {
        self.read_buffers_in_chunks(finder, requests, self.read_chunk())
    }

    /// [`Self::read_buffers`] through a staging buffer of at most `chunk` bytes (a multiple of
    /// the map alignment, 8 at least).
    pub fn read_buffers_in_chunks(
        &self,
        finder: &str,
        requests: &[(&wgpu::Buffer, u64)],
        chunk: u64,
    ) -> Result<Vec<Vec<u8>>, Error> {
        let mut values: Vec<Vec<u8>> = requests
            .iter()
            .map(|&(_, bytes)| vec![0u8; bytes as usize])
            .collect();
        let buffers: Vec<&wgpu::Buffer> = requests.iter().map(|&(buffer, _)| buffer).collect();
        let mut destinations: Vec<&mut [u8]> = values
            .iter_mut()
            .map(|bytes| bytes.as_mut_slice())
            .collect();
        self.read_into(finder, &buffers, &mut destinations, chunk)?;
        Ok(values)
    }

    /// Fills each destination with the first bytes of its buffer (as many as it is long, a
    /// multiple of 4), in rounds through a staging buffer of at most `chunk` bytes.
    fn read_into(
        &self,
        finder: &str,
        buffers: &[&wgpu::Buffer],
        destinations: &mut [&mut [u8]],
        chunk: u64,
    ) -> Result<(), Error> {
        let align = wgpu::MAP_ALIGNMENT.max(wgpu::COPY_BUFFER_ALIGNMENT);
        let chunk = (chunk / align).max(1) * align;
        // Pieces of at most `chunk` bytes, each at an aligned offset of its round's staging.
        let mut rounds: Vec<Vec<(usize, u64, u64, u64)>> = vec![Vec::new()];
        let mut used = 0u64;
        for (index, destination) in destinations.iter().enumerate() {
            let bytes = destination.len() as u64;
            let mut start = 0u64;
            while start < bytes {
                let length = (bytes - start).min(chunk);
                let padded = length.div_ceil(align) * align;
                if used + padded > chunk {
                    rounds.push(Vec::new());
                    used = 0;
                }
                rounds
                    .last_mut()
                    .unwrap()
                    .push((index, start, length, used));
                used += padded;
                start += length;
            }
        }
        for round in rounds.iter().filter(|round| !round.is_empty()) {
            let &(_, _, length, offset) = round.last().unwrap();
            let total = offset + length.div_ceil(align) * align;
            self.read_round(finder, buffers, round, total, destinations)?;
        }
        Ok(())
    }

    /// One round of a read: copies `pieces` (buffer, source offset, length, staging offset)
    /// into the staging buffer, sized to `total` bytes or more, maps it and copies each piece
    /// to the same offset of its buffer's destination.
    fn read_round(
        &self,
        finder: &str,
        buffers: &[&wgpu::Buffer],
        pieces: &[(usize, u64, u64, u64)],
        total: u64,
        destinations: &mut [&mut [u8]],
    ) -> Result<(), Error> {
        let mut kept = self.staging.lock().unwrap();
        if kept.as_ref().is_none_or(|staging| staging.size() < total) {
            *kept = Some(self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("read-back"),
                size: total,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        let staging = kept.as_ref().unwrap();
        let mut encoder = self.device.create_command_encoder(&Default::default());
        for &(index, source, length, offset) in pieces {
            encoder.copy_buffer_to_buffer(buffers[index], source, staging, offset, length);
        }
        self.submit_and_wait(finder, encoder)?;
        let (sender, receiver) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, ..total, move |result| {
            let _ = sender.send(result);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|error| Error::Finder {
                finder: finder.into(),
                reason: format!("waiting for a read-back failed: {error}"),
            })?;
        let failure = |reason: String| Error::Finder {
            finder: finder.into(),
            reason,
        };
        receiver
            .recv()
            .map_err(|_| failure("the read-back was never answered".into()))?
            .map_err(|error| failure(format!("mapping a read-back failed: {error}")))?;
        {
            let view = staging
                .get_mapped_range(..total)
                .map_err(|error| failure(format!("reading a mapped buffer failed: {error}")))?;
            for &(index, source, length, offset) in pieces {
                let (source, length, offset) = (source as usize, length as usize, offset as usize);
                destinations[index][source..source + length]
                    .copy_from_slice(&view[offset..offset + length]);
            }
        }
        staging.unmap();
        Ok(())
    }
}

/// The largest read-back staging buffer: larger reads go in rounds of this size, so that no
/// read asks for a buffer beyond what AMD's and Intel's Vulkan drivers allow.
pub const READ_CHUNK: u64 = 256 << 20;

/// Buffers in a [`PassTimer`]'s read-back ring: how many steps' timestamps may be in
/// flight before the oldest must be waited for.
const TIMESTAMP_RING: usize = 16;

/// One step's timestamps on their way back: a mappable copy and how its mapping went
/// ([`MAPPING`], [`MAPPED`] or [`MAP_FAILED`]).
struct RingSlot {
    staging: wgpu::Buffer,
    /// The step whose timestamps it holds while they are in flight.
    step: Option<usize>,
    mapped: Arc<std::sync::atomic::AtomicU8>,
}

/// A ring slot's mapping has been asked for and has not answered.
const MAPPING: u8 = 0;
/// A ring slot is mapped: its timestamps can be read.
const MAPPED: u8 = 1;
/// A ring slot's mapping failed: its step goes untimed and the slot is free again.
const MAP_FAILED: u8 = 2;

/// GPU timestamps around a fixed number of passes, where the adapter has timestamp queries.
/// Each step's timestamps are resolved and copied into one buffer of a small ring in the
/// step's own submission, then mapped asynchronously and read when ready, a step or a few
/// late: no second submission and no extra wait per step.
pub struct PassTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    passes: u32,
    period_ns: f32,
    ring: Vec<RingSlot>,
    /// Steps whose timestamps have arrived and not yet been taken, with their spans.
    arrived: Vec<(usize, Vec<f64>)>,
}

impl PassTimer {
    /// A timer for `passes` passes, or `None` when the device has no timestamp queries.
    pub fn new(context: &GpuContext, passes: u32) -> Option<Self> {
        if !context
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
        {
            return None;
        }
        let queries = context.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("pass timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: 2 * passes,
        });
        let bytes = (2 * passes as usize * size_of::<u64>()) as u64;
        let resolve = context.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("pass timestamps"),
            size: bytes,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let ring = (0..TIMESTAMP_RING)
            .map(|_| RingSlot {
                staging: context.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("pass timestamps read-back"),
                    size: bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                step: None,
                mapped: Arc::new(std::sync::atomic::AtomicU8::new(MAPPING)),
            })
            .collect();
        Some(Self {
            queries,
            resolve,
            passes,
            period_ns: context.queue.get_timestamp_period(),
            ring,
            arrived: Vec::new(),
        })
    }

    /// Timestamp writes for the start (`begin`) and/or end (`end`) of pass `index`'s span.
    pub fn writes(
        &self,
        index: u32,
        begin: bool,
        end: bool,
    ) -> wgpu::ComputePassTimestampWrites<'_> {
        wgpu::ComputePassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: begin.then_some(2 * index),
            end_of_pass_write_index: end.then_some(2 * index + 1),
        }
    }

    /// Records the resolve of every timestamp of step `step` into the ring, after the timed
    /// passes. Waits first when the ring's buffer for this step still holds an unread step.
    pub fn resolve(
        &mut self,
        context: &GpuContext,
        finder: &str,
        encoder: &mut wgpu::CommandEncoder,
        step: usize,
    ) -> Result<(), Error> {
        let index = step % self.ring.len();
        if self.ring[index].step.is_some() {
            context
                .device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|error| Error::Finder {
                    finder: finder.into(),
                    reason: format!("waiting for timestamps failed: {error}"),
                })?;
            // Everything submitted is done: every slot in flight is mapped now, and kept
            // until taken.
            self.collect_arrived();
        }
        encoder.resolve_query_set(&self.queries, 0..2 * self.passes, &self.resolve, 0);
        let slot = &mut self.ring[index];
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &slot.staging, 0, slot.staging.size());
        slot.step = Some(step);
        Ok(())
    }

    /// Starts mapping step `step`'s timestamps; call after the submission holding them.
    pub fn submitted(&self, step: usize) {
        let slot = &self.ring[step % self.ring.len()];
        let mapped = slot.mapped.clone();
        mapped.store(MAPPING, std::sync::atomic::Ordering::Release);
        slot.staging
            .map_async(wgpu::MapMode::Read, .., move |result| {
                let outcome = if result.is_ok() { MAPPED } else { MAP_FAILED };
                mapped.store(outcome, std::sync::atomic::Ordering::Release);
            });
    }

    /// Every step whose timestamps have arrived since the last call, oldest first, each with
    /// the milliseconds of each pass span: none is lost, however many steps were in flight.
    /// Oldest first across calls too: a step is handed over only once no older step is still
    /// in flight, since mappings may complete out of step order (on a loaded llvmpipe, step 2
    /// once arrived a call before step 1). Frees every slot that has arrived, and every slot
    /// whose mapping failed (its step goes untimed). Never waits (the caller polls the device).
    pub fn harvest(&mut self) -> Vec<(usize, Vec<f64>)> {
        self.collect_arrived();
        let oldest_in_flight = self.ring.iter().filter_map(|slot| slot.step).min();
        take_in_step_order(&mut self.arrived, oldest_in_flight)
    }

    /// Moves every arrived slot's spans to `arrived`, freeing the slot.
    fn collect_arrived(&mut self) {
        let period_ns = self.period_ns as f64;
        for slot in &mut self.ring {
            let Some(step) = slot.step else { continue };
            match slot.mapped.load(std::sync::atomic::Ordering::Acquire) {
                MAPPED => {}
                MAP_FAILED => {
                    slot.step = None;
                    continue;
                }
                _ => continue,
            }
            let spans: Option<Vec<f64>> = slot.staging.get_mapped_range(..).ok().map(|view| {
                bytemuck::pod_collect_to_vec::<u8, u64>(&view)
                    .chunks(2)
                    .map(|pair| span_ms(pair[0], pair[1], period_ns))
                    .collect()
            });
            // Freed whether or not the range could be read, so no slot is lost.
            slot.staging.unmap();
            slot.step = None;
            if let Some(spans) = spans {
                self.arrived.push((step, spans));
            }
        }
    }
}

/// The arrived steps older than `oldest_in_flight` (all of them when none is in flight), in
/// step order, taken from `arrived`; the younger ones stay for a later call.
fn take_in_step_order(
    arrived: &mut Vec<(usize, Vec<f64>)>,
    oldest_in_flight: Option<usize>,
) -> Vec<(usize, Vec<f64>)> {
    arrived.sort_by_key(|(step, _)| *step);
    let ready = oldest_in_flight.map_or(arrived.len(), |oldest| {
        arrived.partition_point(|(step, _)| *step < oldest)
    });
    arrived.drain(..ready).collect()
}

/// The milliseconds from timestamp `begin` to `end` at `period_ns` nanoseconds a tick; an end
/// before its begin (a counter that wrapped or was reset) counts as zero.
pub fn span_ms(begin: u64, end: u64, period_ns: f64) -> f64 {
    end.saturating_sub(begin) as f64 * period_ns / 1e6
}

/// A storage-buffer entry of a bind-group layout.
pub fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A uniform-buffer entry of a bind-group layout.
pub fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

pub use super::shader::MAX_WORKGROUPS_PER_DIMENSION;

/// Workgroup counts covering `invocations` threads, split evenly over x and y when one
/// dimension cannot hold them, so that neither exceeds the limit and fewer than one row of
/// workgroups is idle; shaders rebuild the index from `num_workgroups`.
pub fn dispatch_size(invocations: u32) -> (u32, u32) {
    dispatch_groups(invocations.div_ceil(WORKGROUP_SIZE))
}

/// Records a compute pass called `label` running `pipeline` with its bind group `group` over
/// `invocations` invocations (one per slot, say), no timestamps.
pub fn dispatch_pass(
    encoder: &mut wgpu::CommandEncoder,
    label: &str,
    (pipeline, group): &(wgpu::ComputePipeline, wgpu::BindGroup),
    invocations: u32,
) {
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some(label),
        timestamp_writes: None,
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, group, &[]);
    let (x, y) = dispatch_size(invocations);
    pass.dispatch_workgroups(x, y, 1);
}

/// `groups` workgroups (at least one) split evenly over x and y, as [`dispatch_size`] does;
/// shaders rebuild the workgroup index as `x + y * num_workgroups.x`.
pub fn dispatch_groups(groups: u32) -> (u32, u32) {
    let groups = groups.max(1);
    let rows = groups.div_ceil(MAX_WORKGROUPS_PER_DIMENSION);
    (groups.div_ceil(rows), rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrived_timestamps_are_handed_over_in_step_order_across_calls() {
        let spans = |step: usize| (step, vec![step as f64]);
        let steps = |taken: Vec<(usize, Vec<f64>)>| -> Vec<usize> {
            taken.into_iter().map(|(s, _)| s).collect()
        };
        // Steps 3 and 2 arrived while step 1 is still in flight: nothing yet.
        let mut arrived = vec![spans(3), spans(2)];
        assert_eq!(
            steps(take_in_step_order(&mut arrived, Some(1))),
            Vec::<usize>::new()
        );
        // Step 1 arrived and step 5 is in flight: 1 to 3, in order; 6 waits for 5.
        arrived.extend([spans(6), spans(1)]);
        assert_eq!(
            steps(take_in_step_order(&mut arrived, Some(5))),
            vec![1, 2, 3]
        );
        assert_eq!(
            steps(take_in_step_order(&mut arrived, Some(5))),
            Vec::<usize>::new()
        );
        // Nothing in flight: everything left, with its spans.
        arrived.push(spans(5));
        let taken = take_in_step_order(&mut arrived, None);
        assert_eq!(taken, vec![spans(5), spans(6)]);
        assert!(arrived.is_empty());
    }

    #[test]
    fn dispatches_split_evenly_and_cover_every_invocation() {
        let sizes = [
            1u32,
            63,
            64,
            65,
            65_535 * 64,
            65_535 * 64 + 1,
            4_194_304,
            4_200_000,
            u32::MAX,
        ];
        for invocations in sizes {
            let (x, y) = dispatch_size(invocations);
            let groups = invocations.div_ceil(WORKGROUP_SIZE) as u64;
            let launched = x as u64 * y as u64;
            assert!(x <= MAX_WORKGROUPS_PER_DIMENSION && y <= MAX_WORKGROUPS_PER_DIMENSION);
            assert!(launched >= groups, "{invocations}: {x} × {y}");
            assert!(
                launched - groups < y as u64,
                "{invocations}: {x} × {y} wastes a row"
            );
        }
        // 4,194,304 particles are 65,536 workgroups: 32,768 × 2, not 65,535 × 2.
        assert_eq!(dispatch_size(4_194_304), (32_768, 2));
    }
}
