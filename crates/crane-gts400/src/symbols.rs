//! The functions of the vendor library the driver uses, each listed once with its C
//! declaration and its Rust signature.
//!
//! Both sides of the C ABI are built from this one list, so they cannot drift apart:
//! [`Gts::load`](crate::Gts::load) resolves every [`Symbol`] into a [`Functions`]
//! table, and the test fixture `crates/gts-fake` names its failure injection by
//! [`Symbol`] and builds a [`Functions`] from its own exports (an export missing, or
//! with another signature, does not compile). Its tests also load the built fake with
//! [`Gts::load`](crate::Gts::load), which catches an export that exists in Rust but not
//! under the C name.

use std::os::raw::{c_char, c_double, c_long, c_short, c_ulong};

/// Defines [`Symbol`] and [`Functions`] from one list of `Variant field: fn(args);`,
/// the C name being `GT_` and the variant (the vendor's names are all of that form, so
/// the name cannot be misspelt apart from the variant). Every function returns `short`.
macro_rules! symbols {
    ($( $(#[$doc:meta])* $variant:ident $field:ident: fn($($arg:ty),*); )*) => {
        /// One function of the vendor library (its C declaration as the public headers
        /// show it).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Symbol {
            $( $(#[$doc])* $variant, )*
        }

        impl Symbol {
            /// How many functions the driver uses.
            pub const COUNT: usize = [$(stringify!($variant)),*].len();
            /// Every function, in the order of [`Symbol::NAMES`] (the order they are
            /// resolved in).
            pub const ALL: [Symbol; Symbol::COUNT] = [$(Symbol::$variant),*];
            /// The C names, in the order of [`Symbol::ALL`].
            pub const NAMES: [&'static str; Symbol::COUNT] =
                [$(concat!("GT_", stringify!($variant))),*];
        }

        /// Every function of the vendor library, resolved: one pointer per [`Symbol`],
        /// of the type its C declaration gives.
        #[derive(Debug, Clone, Copy)]
        pub struct Functions {
            $(
                #[doc = concat!("`GT_", stringify!($variant), "`.")]
                pub $field: unsafe extern "C" fn($($arg),*) -> c_short,
            )*
        }

        impl Functions {
            /// Resolve every function from `library`, in the order of [`Symbol::ALL`];
            /// the first one missing is the error.
            ///
            /// # Safety
            ///
            /// `library` exports each [`Symbol`] with the type its field has here (the
            /// vendor library does, by its header), and the pointers are only called
            /// while `library` stays loaded.
            pub(crate) unsafe fn resolve(
                library: &libloading::Library,
            ) -> Result<Functions, Symbol> {
                Ok(Functions {
                    // SAFETY: the caller's contract.
                    $( $field: unsafe { resolve(library, Symbol::$variant) }?, )*
                })
            }
        }
    };
}

symbols! {
    /// `short GT_Open(short channel, short param);`
    Open open: fn(c_short, c_short);
    /// `short GT_Close(void);`
    Close close: fn();
    /// `short GT_Reset(void);`
    Reset reset: fn();
    /// `short GT_LoadConfig(char *file);`
    LoadConfig load_config: fn(*mut c_char);
    /// `short GT_ClrSts(short axis, short count);`
    ClrSts clr_sts: fn(c_short, c_short);
    /// `short GT_AxisOn(short axis);`
    AxisOn axis_on: fn(c_short);
    /// `short GT_AxisOff(short axis);`
    AxisOff axis_off: fn(c_short);
    /// `short GT_GetEncPos(short encoder, double *value, short count, unsigned long *clock);`
    GetEncPos get_enc_pos: fn(c_short, *mut c_double, c_short, *mut c_ulong);
    /// `short GT_GetEncVel(short encoder, double *value, short count, unsigned long *clock);`
    GetEncVel get_enc_vel: fn(c_short, *mut c_double, c_short, *mut c_ulong);
    /// `short GT_SetEncPos(short encoder, long value);`
    SetEncPos set_enc_pos: fn(c_short, c_long);
    /// `short GT_ZeroPos(short axis, short count);`
    ZeroPos zero_pos: fn(c_short, c_short);
    /// `short GT_SetDac(short dac, short *value, short count);`
    SetDac set_dac: fn(c_short, *mut c_short, c_short);
    /// `short GT_GetSts(short axis, long *status, short count, unsigned long *clock);`
    GetSts get_sts: fn(c_short, *mut c_long, c_short, *mut c_ulong);
    /// `short GT_Stop(long mask, long option);`
    Stop stop: fn(c_long, c_long);
    /// `short GT_GetDi(short type, long *value);`
    GetDi get_di: fn(c_short, *mut c_long);
    /// `short GT_SetDoBit(short type, short index, short value);`
    SetDoBit set_do_bit: fn(c_short, c_short, c_short);
}

impl Symbol {
    /// The C name (`GT_Open`, ...).
    pub const fn name(self) -> &'static str {
        Symbol::NAMES[self as usize]
    }

    /// The function of a C name; `None` for a name not in the list.
    pub fn from_name(name: &str) -> Option<Symbol> {
        Symbol::NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| Symbol::ALL[i])
    }
}

/// One function pointer of type `T` for `symbol`, copied out of `library`.
///
/// # Safety
///
/// `T` is the function type of `symbol` in `library`, and the pointer is only called
/// while `library` stays loaded.
unsafe fn resolve<T: Copy>(library: &libloading::Library, symbol: Symbol) -> Result<T, Symbol> {
    // SAFETY: the caller's contract; only the pointer is copied out of the `Symbol`
    // guard, whose lifetime the caller's contract replaces.
    unsafe { library.get::<T>(symbol.name().as_bytes()) }
        .map(|s| *s)
        .map_err(|_| symbol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_symbol_has_its_vendor_name_and_back() {
        assert_eq!(Symbol::COUNT, 16);
        assert_eq!(Symbol::Open.name(), "GT_Open");
        assert_eq!(Symbol::GetEncPos.name(), "GT_GetEncPos");
        assert_eq!(Symbol::SetDoBit.name(), "GT_SetDoBit");
        for (i, s) in Symbol::ALL.iter().enumerate() {
            assert_eq!(*s as usize, i, "ALL is in declaration order");
            assert_eq!(Symbol::from_name(s.name()), Some(*s));
        }
        assert_eq!(Symbol::from_name("GT_Nonexistent"), None);
    }
}
