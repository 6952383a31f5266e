//! The wgpu adapter and device. On machines without a GPU, Mesa's lavapipe (software Vulkan,
//! packages mesa-vulkan-drivers and libvulkan1) provides the "llvmpipe" adapter.

use std::fmt;

/// Why the raster engine could not run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GpuError {
    /// No wgpu adapter on this machine (no GPU driver and no lavapipe).
    NoAdapter(String),
    /// The adapter exists but refused the device or a resource.
    Device(String),
    /// The scene asks for something the raster engine does not do.
    Unsupported(String),
}

impl fmt::Display for GpuError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GpuError::NoAdapter(s) => write!(
                f,
                "no GPU adapter found ({s}); the raster engine needs a Vulkan, Metal, DX12 or GL driver — \
                 on Linux without a GPU install Mesa's software Vulkan: apt-get install mesa-vulkan-drivers libvulkan1"
            ),
            GpuError::Device(s) => write!(f, "GPU device error: {s}"),
            GpuError::Unsupported(s) => write!(f, "{s}"),
        }
    }
}

impl std::error::Error for GpuError {}

/// A device and its queue, with what the adapter can do.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    /// Adapter name and backend, e.g. "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)".
    pub adapter_name: String,
    /// Sample counts the HDR colour format supports as a multisampled render target.
    pub msaa_counts: Vec<u32>,
}

impl Gpu {
    /// The default adapter (wgpu's choice: a discrete/integrated GPU first, else a CPU one).
    pub fn new() -> Result<Gpu, GpuError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Gpu, GpuError> {
        // Vulkan/Metal/DX12 first; GL only where none of them has an adapter (probing GL also
        // probes EGL/Wayland, which prints noise on headless machines). WGPU_BACKEND overrides.
        let request = |backends: wgpu::Backends| async move {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
            desc.backends = backends;
            let instance = wgpu::Instance::new(desc.with_env());
            instance.request_adapter(&wgpu::RequestAdapterOptions::default()).await
        };
        let adapter = match request(wgpu::Backends::PRIMARY).await {
            Ok(a) => a,
            Err(_) => request(wgpu::Backends::all()).await.map_err(|e| GpuError::NoAdapter(e.to_string()))?,
        };
        let (device, queue) = adapter
            .request_device(&Self::device_descriptor(&adapter))
            .await
            .map_err(|e| GpuError::Device(e.to_string()))?;
        Ok(Gpu::from_parts(&adapter, device, queue))
    }

    /// The features and limits the raster engine asks of an adapter (also for a device that
    /// someone else creates, e.g. the viewer's window toolkit).
    pub fn device_descriptor(adapter: &wgpu::Adapter) -> wgpu::DeviceDescriptor<'static> {
        let want = wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES;
        wgpu::DeviceDescriptor {
            label: Some("illum"),
            required_features: adapter.features() & want,
            required_limits: adapter.limits(),
            ..Default::default()
        }
    }

    /// A `Gpu` on a device created with [`Gpu::device_descriptor`] from `adapter`.
    pub fn from_parts(adapter: &wgpu::Adapter, device: wgpu::Device, queue: wgpu::Queue) -> Gpu {
        let info = adapter.get_info();
        let adapter_name = format!("{} ({:?})", info.name, info.backend);
        let has_format_features = device.features().contains(wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES);
        let flags = adapter.get_texture_format_features(crate::raster::HDR_FORMAT).flags;
        let msaa_counts = [1u32, 2, 4, 8, 16]
            .into_iter()
            .filter(|&n| n == 1 || (has_format_features && flags.sample_count_supported(n)))
            .collect();
        Gpu { device, queue, adapter_name, msaa_counts }
    }
}

/// The adapter for a GPU test, or None after printing why the test skips. With
/// `ILLUM_REQUIRE_GPU=1` (set by .ci/run once lavapipe is installed) a missing adapter fails.
pub fn gpu_for_test(test: &str) -> Option<Gpu> {
    match Gpu::new() {
        Ok(g) => {
            eprintln!("{test}: on {}", g.adapter_name);
            Some(g)
        }
        Err(e) => {
            if std::env::var("ILLUM_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("{test}: ILLUM_REQUIRE_GPU=1 but {e}");
            }
            eprintln!("SKIP: {test}: {e}");
            None
        }
    }
}
