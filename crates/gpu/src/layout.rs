//! Structs and constants shared by Rust and WGSL, declared once in Rust.
//!
//! `gpu_struct!` declares a `#[repr(C)]` bytemuck `Pod` struct and, from the same token list,
//! the WGSL `struct` text; `gpu_consts!` declares Rust constants and their WGSL `const` lines.
//! The shaders are assembled as `prelude() + feature.wgsl`, so no struct is ever typed twice.
//! `tests::every_generated_struct_has_the_rust_layout` parses the prelude with naga and checks
//! that each WGSL member offset and struct size equals Rust's `offset_of!`/`size_of`.

/// A Rust field type and its WGSL spelling.
pub trait WgslType {
    const WGSL: &'static str;
}

impl WgslType for f32 {
    const WGSL: &'static str = "f32";
}
impl WgslType for u32 {
    const WGSL: &'static str = "u32";
}
impl WgslType for i32 {
    const WGSL: &'static str = "i32";
}
impl WgslType for [f32; 2] {
    const WGSL: &'static str = "vec2<f32>";
}
impl WgslType for [f32; 3] {
    const WGSL: &'static str = "vec3<f32>";
}
impl WgslType for [f32; 4] {
    const WGSL: &'static str = "vec4<f32>";
}
impl WgslType for [[f32; 4]; 4] {
    const WGSL: &'static str = "mat4x4<f32>";
}

/// One member of a shared struct, as Rust lays it out.
#[derive(Debug, Clone, Copy)]
pub struct FieldInfo {
    pub name: &'static str,
    pub wgsl: &'static str,
    /// Byte offset in the Rust struct.
    pub offset: usize,
}

/// A struct whose WGSL twin is generated.
pub trait GpuStruct: bytemuck::Pod {
    const NAME: &'static str;
    fn fields() -> Vec<FieldInfo>;
    /// The WGSL `struct` declaration.
    fn wgsl() -> String {
        let mut s = format!("struct {} {{\n", Self::NAME);
        for f in Self::fields() {
            s += &format!("    {}: {},\n", f.name, f.wgsl);
        }
        s + "}\n"
    }
}

/// Declares a shared struct: `#[repr(C)]`, `Pod`, and its generated WGSL text.
#[macro_export]
macro_rules! gpu_struct {
    ($(#[$m:meta])* pub struct $name:ident { $($(#[$fm:meta])* pub $f:ident : $t:ty),* $(,)? }) => {
        $(#[$m])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct $name { $($(#[$fm])* pub $f: $t),* }
        impl $crate::layout::GpuStruct for $name {
            const NAME: &'static str = stringify!($name);
            fn fields() -> Vec<$crate::layout::FieldInfo> {
                vec![$($crate::layout::FieldInfo {
                    name: stringify!($f),
                    wgsl: <$t as $crate::layout::WgslType>::WGSL,
                    offset: core::mem::offset_of!($name, $f),
                }),*]
            }
        }
    };
}

/// Declares Rust constants and a function returning their WGSL `const` declarations.
#[macro_export]
macro_rules! gpu_consts {
    ($fn_name:ident; $($(#[$m:meta])* $name:ident : $t:ident = $v:expr;)*) => {
        $($(#[$m])* pub const $name: $t = $v;)*
        /// The WGSL `const` declarations of these constants.
        pub fn $fn_name() -> String {
            let mut s = String::new();
            $(s += &$crate::layout::wgsl_const(stringify!($name), stringify!($t), $name as f64);)*
            s
        }
    };
}

/// `const NAME: ty = value;` with the literal suffix WGSL needs.
pub fn wgsl_const(name: &str, ty: &str, v: f64) -> String {
    match ty {
        "u32" => format!("const {name}: u32 = {}u;\n", v as u64),
        "i32" => format!("const {name}: i32 = {}i;\n", v as i64),
        // {:e} prints the shortest round-trip f64; the f32 literal is then the nearest f32.
        _ => format!("const {name}: f32 = {:e};\n", v as f32 as f64),
    }
}

/// Every generated declaration: constants, then structs. Shaders start with this text.
pub fn prelude() -> String {
    use crate::raster::{GpuFrame, GpuPrimitive, GpuVertex};
    use crate::shading::{GpuLight, GpuMaterial};
    use crate::shadow::GpuShadowView;
    let mut s = String::from("// ---- generated from Rust by illum_gpu::layout (do not edit) ----\n");
    s += &crate::shading::wgsl_consts();
    s += &crate::raster::wgsl_consts();
    s += &crate::shadow::wgsl_consts();
    s += &GpuMaterial::wgsl();
    s += &GpuLight::wgsl();
    s += &GpuFrame::wgsl();
    s += &GpuPrimitive::wgsl();
    s += &GpuVertex::wgsl();
    s += &GpuShadowView::wgsl();
    s += &crate::ssao::GpuSsao::wgsl();
    s + "// ---- end of generated text ----\n"
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::{GpuFrame, GpuPrimitive, GpuVertex};
    use crate::shading::{GpuLight, GpuMaterial};
    use crate::shadow::GpuShadowView;

    fn check<T: GpuStruct>(module: &naga::Module) {
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(T::NAME))
            .unwrap_or_else(|| panic!("{} missing from the prelude", T::NAME));
        let naga::TypeInner::Struct { members, span } = &ty.inner else { panic!("{} is not a struct", T::NAME) };
        let fields = T::fields();
        assert_eq!(members.len(), fields.len(), "{}", T::NAME);
        for (m, f) in members.iter().zip(&fields) {
            assert_eq!(m.name.as_deref(), Some(f.name));
            assert_eq!(
                m.offset as usize,
                f.offset,
                "{}.{}: WGSL offset {} vs Rust {}",
                T::NAME,
                f.name,
                m.offset,
                f.offset
            );
        }
        assert_eq!(*span as usize, std::mem::size_of::<T>(), "{}: WGSL size vs Rust size", T::NAME);
    }

    #[test]
    fn every_generated_struct_has_the_rust_layout() {
        let module = naga::front::wgsl::parse_str(&prelude()).expect("prelude parses");
        check::<GpuMaterial>(&module);
        check::<GpuLight>(&module);
        check::<GpuFrame>(&module);
        check::<GpuPrimitive>(&module);
        check::<GpuVertex>(&module);
        check::<GpuShadowView>(&module);
        check::<crate::ssao::GpuSsao>(&module);
    }

    #[test]
    fn constants_are_emitted_with_wgsl_suffixes() {
        assert_eq!(wgsl_const("A", "u32", 3.0), "const A: u32 = 3u;\n");
        let pi = wgsl_const("PI", "f32", std::f64::consts::PI);
        let v: f32 = pi.trim_start_matches("const PI: f32 = ").trim_end_matches(";\n").parse().unwrap();
        assert_eq!(v, std::f32::consts::PI);
    }
}
