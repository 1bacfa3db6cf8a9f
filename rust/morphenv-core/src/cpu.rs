//! Which instruction-set extensions the running CPU has, for the one hot loop compiled twice.
//!
//! The plant's arithmetic is written with `mul_add`: a fused multiply-add rounds once, so its
//! result is the same on every machine, but only a CPU with FMA units computes it in one
//! instruction; elsewhere (and in code compiled for baseline x86-64) it is a libm call, exact and
//! slower. [`Simulation::step`](crate::sim::Simulation::step) therefore runs a copy compiled for
//! x86-64-v3 (AVX2 and FMA) when the CPU has it, and the baseline copy otherwise: the same
//! operations, so the same results bit for bit. aarch64 has FMA in its baseline.

/// True when the x86-64-v3 copies may run: AVX2, FMA and the scalar extensions of that level
/// (each copy enables exactly these, `"avx2,fma,bmi1,bmi2,lzcnt,popcnt"`), and
/// `MORPHENV_PORTABLE` is unset or empty (any other value forces the baseline copies, to
/// compare the two).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn has_x86_64_v3() -> bool {
    use std::sync::OnceLock;
    static V3: OnceLock<bool> = OnceLock::new();
    *V3.get_or_init(|| {
        std::env::var_os("MORPHENV_PORTABLE").is_none_or(|v| v.is_empty())
            && is_x86_feature_detected!("avx2")
            && is_x86_feature_detected!("fma")
            && is_x86_feature_detected!("bmi1")
            && is_x86_feature_detected!("bmi2")
            && is_x86_feature_detected!("lzcnt")
            && is_x86_feature_detected!("popcnt")
    })
}

/// A function whose body runs compiled for x86-64-v3 when the CPU has it (see the module docs):
/// the one place that calls such a copy, so the one `unsafe` the dispatch needs.
///
/// A free function is written whole inside the macro; it suits the cold paths the hot step calls
/// out of line (inlined there, they would double its code; compiled only for the baseline, their
/// `mul_add`s would be libm calls). A method, inside its `impl` block, is written as its
/// signature followed by `=> Type::body;`, naming the `#[inline(always)]` method that holds its
/// body: the macro emits the dispatching method, and the x86-64-v3 copy as a function of the
/// concrete `Type` (a nested function cannot name `Self`, and the body is a method so that its
/// `self` is the caller's).
macro_rules! with_x86_64_v3 {
    (
        $(#[$attr:meta])*
        $vis:vis fn $name:ident $(<$(const $generic:ident: $generic_ty:ty),*>)? ($($arg:ident: $arg_ty:ty),* $(,)?) -> $ret:ty $body:block
    ) => {
        $(#[$attr])*
        $vis fn $name $(<$(const $generic: $generic_ty),*>)? ($($arg: $arg_ty),*) -> $ret {
            #[inline(always)]
            fn body $(<$(const $generic: $generic_ty),*>)? ($($arg: $arg_ty),*) -> $ret $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
            fn v3 $(<$(const $generic: $generic_ty),*>)? ($($arg: $arg_ty),*) -> $ret {
                body $(::<$($generic),*>)? ($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            if $crate::cpu::has_x86_64_v3() {
                // SAFETY: `v3` only needs its target features to exist, and `has_x86_64_v3`
                // has detected every one of them (the same list) on this CPU.
                return unsafe { v3 $(::<$($generic),*>)? ($($arg),*) };
            }
            body $(::<$($generic),*>)? ($($arg),*)
        }
    };
    (
        $(#[$attr:meta])*
        $vis:vis fn $name:ident(&$self:ident $(, $arg:ident: $arg_ty:ty)* $(,)?) -> $ret:ty => $ty:ident::$body:ident;
    ) => {
        with_x86_64_v3!(@method [$(#[$attr])*] [$vis] $name [&] [&$ty] $self ($($arg: $arg_ty),*) -> $ret, $body);
    };
    (
        $(#[$attr:meta])*
        $vis:vis fn $name:ident(&mut $self:ident $(, $arg:ident: $arg_ty:ty)* $(,)?) -> $ret:ty => $ty:ident::$body:ident;
    ) => {
        with_x86_64_v3!(@method [$(#[$attr])*] [$vis] $name [&mut] [&mut $ty] $self ($($arg: $arg_ty),*) -> $ret, $body);
    };
    (
        @method [$($attr:tt)*] [$vis:vis] $name:ident [$($receiver:tt)+] [$($this_ty:tt)+] $self:ident
        ($($arg:ident: $arg_ty:ty),*) -> $ret:ty, $body:ident
    ) => {
        $($attr)*
        $vis fn $name($($receiver)+ $self, $($arg: $arg_ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
            fn v3(this: $($this_ty)+, $($arg: $arg_ty),*) -> $ret {
                this.$body($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            if $crate::cpu::has_x86_64_v3() {
                // SAFETY: `v3` only needs its target features to exist, and `has_x86_64_v3`
                // has detected every one of them (the same list) on this CPU.
                return unsafe { v3($self, $($arg),*) };
            }
            $self.$body($($arg),*)
        }
    };
}
