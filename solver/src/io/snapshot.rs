//! HDF5 snapshots with `hdf5-pure` (no system library). The layout is Gadget's HDF5 one where
//! it has a name (yt's Gadget frontend loads it: `yt.load("snap_00001.h5")`; its domain is
//! [0, BoxSize]^3, so a box not at the origin needs `bounding_box=` from BoxLo and BoxHi),
//! and SWIFT's names for the MHD fields; h5py reads it directly:
//!
//! ```text
//! /Header                  attributes: Time, Step, Dimension, BoxSize (the largest side, as
//!                          Gadget's cubic box), BoxLo[3],
//!                          BoxHi[3], Periodic[3], NumPart_ThisFile[6], NumPart_Total[6],
//!                          NumPart_Total_HighWord[6], MassTable[6], NumFilesPerSnapshot,
//!                          Redshift, Units ("code units, mu0 = 1"), Code, Kernel, Scene (TOML),
//!                          SnapshotVersion; with a scene's `[units]`: UnitLength_in_cm,
//!                          UnitMass_in_g, UnitVelocity_in_cm_per_s, UnitTime_in_s,
//!                          UnitDensity_in_cgs, UnitMagneticField_in_gauss (B in code units
//!                          times it is gauss), GravityConstantInternal (1)
//! /Units                   with `[units]`: SWIFT's five "Unit ... in cgs (U_.)" attributes
//! /PartType0/Coordinates               (n, 3) f64  x (all three components, whatever the dimension)
//!           /Velocities                (n, 3) f64  v
//!           /Masses                    (n)    f64  m
//!           /SmoothingLength           (n)    f64  h
//!           /Density                   (n)    f64  rho
//!           /InternalEnergy            (n)    f64  u (specific)
//!           /MagneticFluxDensities     (n, 3) f64  B = rho * (B/rho)
//!           /MagneticFluxDensitiesPerDensity (n, 3) f64  B/rho, the evolved variable
//!           /CleaningField             (n)    f64  psi/c_h (or psi in the TP12 form), evolved
//!           /CleaningSpeed             (n)    f64  c_h
//!           /DivergenceError           (n)    f64  h |div B| / |B| (0 where B = 0)
//!           /ViscosityParameters       (n)    f64  alpha
//!           /Pressures                 (n)    f64  P
//!           /ParticleIDs               (n)    u64  each particle's place when the run began
//!                                                 (rows are in memory order, which the run
//!                                                 re-sorts along a Hilbert curve: sort by
//!                                                 this to follow particles between files)
//! /RestartState/<field>                the other fields of `Particles` under their Rust names
//!                                      (rates of the last evaluation, B, grad B, ...), so that
//!                                      a restart continues with the same bits (a field
//!                                      the run does not use may be stored empty, (0,))
//!              /list_x  (n, 3) f64     the positions and h the run's neighbour list was built
//!              /list_h  (n)    f64     from, which decide its sums' bits (empty: no list)
//! ```
//!
//! Every value is stored as f64 exactly (no conversion). A file is built in memory, written
//! to `<path>.tmp` and renamed over `<path>`, so a crash never leaves a torn snapshot.
use crate::blocks::Blocks;
use crate::derivs::{Domain, ListOrigin};
use crate::diagnostics::div_b_error;
use crate::integrate::HalfStep;
use crate::particles::Particles;
use crate::rt::Boundary;
use hdf5_pure::{AttrValue, DType, File, FileBuilder};
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Rows per chunk of a dataset. Chunked storage carries a Fletcher-32 checksum per chunk,
/// which the reader verifies: a restart refuses a corrupted file instead of continuing
/// from it.
const CHUNK_ROWS: u64 = 1 << 16;

/// A dataset of `shape`, chunked and checksummed (an empty one is stored plain: a chunk
/// cannot be empty).
trait Checksummed {
    fn checksummed(&mut self, shape: &[u64]) -> &mut Self;
}

impl Checksummed for hdf5_pure::DatasetBuilder {
    fn checksummed(&mut self, shape: &[u64]) -> &mut Self {
        self.with_shape(shape);
        if shape.iter().all(|&d| d > 0) {
            let mut chunk = shape.to_vec();
            chunk[0] = chunk[0].min(CHUNK_ROWS);
            self.with_chunks(&chunk).with_fletcher32();
        }
        self
    }
}

/// A digest of a snapshot's state: the sum, over its datasets, of a 64-bit FNV-1a hash of
/// each one's group, name and values' bits, plus one of the header's state (time, step,
/// dimension, box, scene text). It covers what the datasets' checksums do not: their shapes
/// and names and the header, so a flipped bit in a file's structure cannot change what a
/// restart reads without the reader noticing (`RestartState/StateDigest`, checked on read).
struct Digest(std::cell::Cell<u64>);

impl Digest {
    fn fnv(words: impl Iterator<Item = u64>, label: &str) -> u64 {
        let mut h = 0xcbf29ce484222325u64;
        for b in label.bytes().map(u64::from).chain(words) {
            h = (h ^ b).wrapping_mul(0x100000001b3);
        }
        h
    }
    fn add(&self, group: &str, name: &str, words: impl Iterator<Item = u64>) {
        let h = Self::fnv(words, &format!("{group}/{name}"));
        self.0.set(self.0.get().wrapping_add(h));
    }
    fn f64s(&self, group: &str, name: &str, v: &[f64]) {
        self.add(group, name, v.iter().map(|x| x.to_bits()));
    }
    fn of_header(t: f64, step: u64, dim: usize, domain: &Domain, scene_text: &str) -> Digest {
        let d = Digest(std::cell::Cell::new(0));
        let mut w = vec![t.to_bits(), step, dim as u64];
        w.extend(
            domain
                .lo
                .iter()
                .chain(&domain.hi)
                .chain(&domain.bnd.period)
                .map(|x| x.to_bits()),
        );
        w.extend(scene_text.bytes().map(u64::from));
        d.add("Header", "state", w.into_iter());
        d
    }
}

pub const UNITS: &str = "code units, mu0 = 1";
/// 2: Gadget's names for h, rho and u, a scalar BoxSize, checksummed datasets (version 1
/// files, with SWIFT's plural names, are read too)
pub const VERSION: i64 = 2;

/// What a snapshot holds.
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub particles: Particles,
    pub t: f64,
    pub step: u64,
    pub dim: usize,
    pub domain: Domain,
    /// the TOML text of the scene that wrote it
    pub scene_text: String,
    /// true if every particle field was read (a `RestartState` group): an exact restart
    pub complete: bool,
    /// the positions and h the writing run's neighbour list was built from (empty if it had
    /// none, or the file does not say): `io::restore` rebuilds that list
    pub list_x: Vec<[f64; 3]>,
    pub list_h: Vec<f64>,
    /// where each particle's individual step stood (`RestartState/step_*`, `half_*`), if the
    /// writing run had individual time steps
    pub stepping: Option<(Blocks, Vec<HalfStep>)>,
}

/// A run's individual time steps: the hierarchy and each particle's half-kicked values.
#[derive(Clone, Copy)]
pub struct Stepping<'a> {
    pub blocks: &'a Blocks,
    pub half: &'a [HalfStep],
}

impl Snapshot {
    /// Where the writing run's neighbour list came from, if the file says (and says it for
    /// every particle).
    pub fn list_origin(&self) -> Option<ListOrigin<'_>> {
        let n = self.particles.len();
        (n > 0 && self.list_x.len() == n && self.list_h.len() == n).then_some(ListOrigin {
            x: &self.list_x,
            h: &self.list_h,
        })
    }
}

fn flat3(v: &[[f64; 3]]) -> Vec<f64> {
    v.iter().flat_map(|a| a.iter().copied()).collect()
}
fn flat9(v: &[[f64; 9]]) -> Vec<f64> {
    v.iter().flat_map(|a| a.iter().copied()).collect()
}

/// The `.tmp` file a snapshot is first written to.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_os_string();
    s.push(".tmp");
    PathBuf::from(s)
}

/// The snapshot's bytes (the whole HDF5 file).
#[allow(clippy::too_many_arguments)]
pub fn snapshot_bytes(
    p: &Particles,
    t: f64,
    step: u64,
    dim: usize,
    domain: &Domain,
    scene_text: &str,
    list: Option<ListOrigin<'_>>,
    stepping: Option<Stepping<'_>>,
) -> Result<Vec<u8>, String> {
    // Destructured without `..`: a field added to `Particles` must be added here too.
    let Particles {
        id,
        x,
        v,
        u,
        bevol,
        psi_ev,
        alpha,
        alpha_ep,
        beta_ep,
        m,
        h,
        rho,
        omega,
        div_v,
        curl_v,
        ddivv_dt,
        p: pressure,
        cs,
        b,
        vwave,
        c_h,
        psi,
        f_borve,
        alpha_b,
        dvdt,
        dudt,
        dbevol,
        div_b,
        div_b_sym,
        grad_b,
        curl_b,
        drhodt,
        vsig_max,
        phi,
        zeta,
        dpsi,
        dalpha,
        alpha_loc,
        d2hdt2,
    } = p;
    let n = p.len();
    let nn = n as u64;
    {
        // the fields in PartType0 have n entries; the others n, or none if unused
        let core: &[(&str, usize)] = &[
            ("x", x.len()),
            ("v", v.len()),
            ("u", u.len()),
            ("bevol", bevol.len()),
            ("psi_ev", psi_ev.len()),
            ("alpha", alpha.len()),
            ("m", m.len()),
            ("h", h.len()),
            ("rho", rho.len()),
            ("p", pressure.len()),
        ];
        if let Some((f, l)) = core.iter().find(|(_, l)| *l != n) {
            return Err(format!("particle field `{f}` has {l} entries, not {n}"));
        }
        let rest: &[(&str, usize)] = &[
            ("c_h", c_h.len()),
            ("alpha_ep", alpha_ep.len()),
            ("beta_ep", beta_ep.len()),
            ("omega", omega.len()),
            ("div_v", div_v.len()),
            ("curl_v", curl_v.len()),
            ("cs", cs.len()),
            ("b", b.len()),
            ("vwave", vwave.len()),
            ("psi", psi.len()),
            ("f_borve", f_borve.len()),
            ("alpha_b", alpha_b.len()),
            ("dvdt", dvdt.len()),
            ("dudt", dudt.len()),
            ("dbevol", dbevol.len()),
            ("div_b", div_b.len()),
            ("div_b_sym", div_b_sym.len()),
            ("grad_b", grad_b.len()),
            ("curl_b", curl_b.len()),
            ("drhodt", drhodt.len()),
            ("vsig_max", vsig_max.len()),
            ("phi", phi.len()),
            ("zeta", zeta.len()),
            ("dpsi", dpsi.len()),
            ("dalpha", dalpha.len()),
            ("alpha_loc", alpha_loc.len()),
            ("ddivv_dt", ddivv_dt.len()),
            ("d2hdt2", d2hdt2.len()),
        ];
        if let Some((f, l)) = rest.iter().find(|(_, l)| *l != n && *l != 0) {
            return Err(format!("particle field `{f}` has {l} entries, not {n} (or none)"));
        }
    }
    if !(1..=3).contains(&dim) {
        return Err(format!("dimension {dim} is not 1, 2 or 3"));
    }
    let mut fb = FileBuilder::new();

    // header
    let mut hd = fb.create_group("Header");
    let size = (0..3).map(|k| domain.hi[k] - domain.lo[k]).fold(0.0, f64::max);
    let periodic: Vec<i32> = (0..3).map(|k| (domain.bnd.period[k] > 0.0) as i32).collect();
    hd.set_attr("Time", AttrValue::F64(t));
    hd.set_attr("Redshift", AttrValue::F64(0.0));
    hd.set_attr("Step", AttrValue::I64(step as i64));
    hd.set_attr("Dimension", AttrValue::I32(dim as i32));
    hd.set_attr("BoxSize", AttrValue::F64(size));
    hd.set_attr("BoxLo", AttrValue::F64Array(domain.lo.to_vec()));
    hd.set_attr("BoxHi", AttrValue::F64Array(domain.hi.to_vec()));
    hd.set_attr("Periodic", AttrValue::I32Array(periodic));
    hd.set_attr("BoundaryPeriod", AttrValue::F64Array(domain.bnd.period.to_vec()));
    hd.set_attr("NumPart_ThisFile", AttrValue::I64Array(vec![n as i64, 0, 0, 0, 0, 0]));
    hd.set_attr("NumPart_Total", AttrValue::U32Array(vec![n as u32, 0, 0, 0, 0, 0]));
    hd.set_attr(
        "NumPart_Total_HighWord",
        AttrValue::U32Array(vec![(nn >> 32) as u32, 0, 0, 0, 0, 0]),
    );
    hd.set_attr("MassTable", AttrValue::F64Array(vec![0.0; 6]));
    hd.set_attr("NumFilesPerSnapshot", AttrValue::I32(1));
    // fixed-length strings, as SWIFT and Gadget write them: yt's frontends decode them as bytes
    hd.set_attr("Units", AttrValue::AsciiString(UNITS.into()));
    hd.set_attr("Code", AttrValue::AsciiString("spmhd".into()));
    hd.set_attr("Scene", AttrValue::String(scene_text.into()));
    hd.set_attr("SnapshotVersion", AttrValue::I64(VERSION));
    // the code units in cgs when the scene gives them (`[units]`, G = 1), under Gadget's
    // names in the header and SWIFT's in /Units, so that a reader's script can convert
    let units = toml::from_str::<crate::scene::schema::SceneFile>(scene_text)
        .ok()
        .and_then(|f| f.units)
        .map(|u| crate::config::Units {
            length_cm: u.length_cm,
            mass_g: u.mass_g,
        });
    if let Some(u) = units {
        hd.set_attr("UnitLength_in_cm", AttrValue::F64(u.length_cm));
        hd.set_attr("UnitMass_in_g", AttrValue::F64(u.mass_g));
        hd.set_attr("UnitVelocity_in_cm_per_s", AttrValue::F64(u.velocity_cm_s()));
        hd.set_attr("UnitTime_in_s", AttrValue::F64(u.time_s()));
        hd.set_attr("UnitDensity_in_cgs", AttrValue::F64(u.density_g_cm3()));
        hd.set_attr("UnitMagneticField_in_gauss", AttrValue::F64(u.field_gauss()));
        hd.set_attr("GravityConstantInternal", AttrValue::F64(1.0));
    }
    fb.add_group(hd.finish());
    if let Some(u) = units {
        let mut ug = fb.create_group("Units");
        ug.set_attr("Unit length in cgs (U_L)", AttrValue::F64(u.length_cm));
        ug.set_attr("Unit mass in cgs (U_M)", AttrValue::F64(u.mass_g));
        ug.set_attr("Unit time in cgs (U_t)", AttrValue::F64(u.time_s()));
        ug.set_attr("Unit current in cgs (U_I)", AttrValue::F64(1.0));
        ug.set_attr("Unit temperature in cgs (U_T)", AttrValue::F64(1.0));
        fb.add_group(ug.finish());
    }

    let dig = Digest::of_header(t, step, dim, domain, scene_text);
    // PartType0: what a reader wants
    let mut g = fb.create_group("PartType0");
    let vec3 = |g: &mut hdf5_pure::GroupBuilder, name: &str, data: &[[f64; 3]], what: &str| {
        let flat = flat3(data);
        dig.f64s("PartType0", name, &flat);
        g.create_dataset(name)
            .with_f64_data(&flat)
            .checksummed(&[nn, 3])
            .set_attr("Description", AttrValue::VarLenString(what.into()));
    };
    let scal = |g: &mut hdf5_pure::GroupBuilder, name: &str, data: &[f64], what: &str| {
        dig.f64s("PartType0", name, data);
        g.create_dataset(name)
            .with_f64_data(data)
            .checksummed(&[nn])
            .set_attr("Description", AttrValue::VarLenString(what.into()));
    };
    let bfield: Vec<[f64; 3]> = (0..n)
        .map(|a| [rho[a] * bevol[a][0], rho[a] * bevol[a][1], rho[a] * bevol[a][2]])
        .collect();
    let full = |l: usize| l == n;
    let div_err: Vec<f64> = if full(b.len()) && full(div_b.len()) {
        (0..n).map(|a| div_b_error(p, a)).collect()
    } else {
        vec![0.0; n]
    };
    let c_h_out: Vec<f64> = if full(c_h.len()) { c_h.clone() } else { vec![0.0; n] };
    vec3(
        &mut g,
        "Coordinates",
        x,
        "positions (the first Dimension components are used)",
    );
    vec3(&mut g, "Velocities", v, "velocities");
    scal(&mut g, "Masses", m, "masses");
    scal(&mut g, "SmoothingLength", h, "smoothing lengths h");
    scal(&mut g, "Density", rho, "SPH densities");
    scal(&mut g, "InternalEnergy", u, "specific thermal energies");
    vec3(&mut g, "MagneticFluxDensities", &bfield, "B = rho (B/rho), mu0 = 1");
    vec3(
        &mut g,
        "MagneticFluxDensitiesPerDensity",
        bevol,
        "B/rho, the evolved variable",
    );
    scal(
        &mut g,
        "CleaningField",
        psi_ev,
        "the evolved cleaning field (psi/c_h, or psi in the TP12 form)",
    );
    scal(&mut g, "CleaningSpeed", &c_h_out, "cleaning wave speed c_h");
    scal(&mut g, "DivergenceError", &div_err, "h |div B| / |B| (0 where B = 0)");
    scal(&mut g, "ViscosityParameters", alpha, "artificial viscosity alpha");
    scal(&mut g, "Pressures", pressure, "pressures");
    let ids: Vec<u64> = if full(id.len()) { id.clone() } else { (0..nn).collect() };
    dig.add("PartType0", "ParticleIDs", ids.iter().copied());
    g.create_dataset("ParticleIDs")
        .with_u64_data(&ids)
        .checksummed(&[nn])
        .set_attr(
            "Description",
            AttrValue::VarLenString("each particle's place when the run began (rows are re-sorted in memory)".into()),
        );
    fb.add_group(g.finish());

    // RestartState: the rest of the state, under the field names
    let mut r = fb.create_group("RestartState");
    r.set_attr(
        "Description",
        AttrValue::VarLenString(
            "particle fields not in PartType0, by their names in spmhd's Particles, and list_x, list_h: \
             the positions and h the run's neighbour list was built from (empty: none); with PartType0 \
             they are the whole state, so a restart continues bit for bit"
                .into(),
        ),
    );
    let rs3 = |r: &mut hdf5_pure::GroupBuilder, name: &str, d: &[[f64; 3]]| {
        let flat = flat3(d);
        dig.f64s("RestartState", name, &flat);
        r.create_dataset(name)
            .with_f64_data(&flat)
            .checksummed(&[d.len() as u64, 3]);
    };
    let rs1 = |r: &mut hdf5_pure::GroupBuilder, name: &str, d: &[f64]| {
        dig.f64s("RestartState", name, d);
        r.create_dataset(name).with_f64_data(d).checksummed(&[d.len() as u64]);
    };
    rs1(&mut r, "c_h", c_h);
    rs1(&mut r, "alpha_ep", alpha_ep);
    rs1(&mut r, "beta_ep", beta_ep);
    rs1(&mut r, "omega", omega);
    rs1(&mut r, "div_v", div_v);
    rs3(&mut r, "curl_v", curl_v);
    rs1(&mut r, "cs", cs);
    rs3(&mut r, "b", b);
    rs1(&mut r, "vwave", vwave);
    rs1(&mut r, "psi", psi);
    rs1(&mut r, "f_borve", f_borve);
    rs1(&mut r, "alpha_b", alpha_b);
    rs3(&mut r, "dvdt", dvdt);
    rs1(&mut r, "dudt", dudt);
    rs3(&mut r, "dbevol", dbevol);
    rs1(&mut r, "div_b", div_b);
    rs1(&mut r, "div_b_sym", div_b_sym);
    let gb = flat9(grad_b);
    dig.f64s("RestartState", "grad_b", &gb);
    r.create_dataset("grad_b")
        .with_f64_data(&gb)
        .checksummed(&[grad_b.len() as u64, 9]);
    rs3(&mut r, "curl_b", curl_b);
    rs1(&mut r, "drhodt", drhodt);
    rs1(&mut r, "vsig_max", vsig_max);
    rs1(&mut r, "phi", phi);
    rs1(&mut r, "zeta", zeta);
    rs1(&mut r, "dpsi", dpsi);
    rs1(&mut r, "dalpha", dalpha);
    rs1(&mut r, "alpha_loc", alpha_loc);
    rs1(&mut r, "ddivv_dt", ddivv_dt);
    rs1(&mut r, "d2hdt2", d2hdt2);
    match list {
        Some(l) if l.x.len() == nn as usize && l.h.len() == nn as usize => {
            rs3(&mut r, "list_x", l.x);
            rs1(&mut r, "list_h", l.h);
        }
        Some(l) => {
            return Err(format!(
                "the neighbour list's origin has {} positions and {} h for {nn} particles",
                l.x.len(),
                l.h.len()
            ))
        }
        None => {
            rs3(&mut r, "list_x", &[]);
            rs1(&mut r, "list_h", &[]);
        }
    }
    if let Some(st) = stepping {
        let (b, hs) = (st.blocks, st.half);
        if b.level.len() != n || hs.len() != n {
            return Err(format!(
                "the time-step hierarchy has {} particles and {} half steps for {n} particles",
                b.level.len(),
                hs.len()
            ));
        }
        // ticks below 2^53 are exact as 64-bit floats
        rs1(&mut r, "block", &[b.t0, b.length, b.tick as f64]);
        rs1(
            &mut r,
            "step_start",
            &b.start.iter().map(|&k| k as f64).collect::<Vec<_>>(),
        );
        rs1(&mut r, "step_end", &b.end.iter().map(|&k| k as f64).collect::<Vec<_>>());
        rs1(
            &mut r,
            "step_level",
            &b.level.iter().map(|&l| l as f64).collect::<Vec<_>>(),
        );
        rs1(
            &mut r,
            "step_planned",
            &b.planned.iter().map(|&k| k as f64).collect::<Vec<_>>(),
        );
        rs3(&mut r, "half_v", &hs.iter().map(|h| h.v).collect::<Vec<_>>());
        rs1(&mut r, "half_u", &hs.iter().map(|h| h.u).collect::<Vec<_>>());
        rs3(&mut r, "half_bevol", &hs.iter().map(|h| h.bevol).collect::<Vec<_>>());
        rs1(&mut r, "half_psi", &hs.iter().map(|h| h.psi).collect::<Vec<_>>());
        rs1(&mut r, "half_alpha", &hs.iter().map(|h| h.alpha).collect::<Vec<_>>());
        rs1(&mut r, "half_hdot", &hs.iter().map(|h| h.hdot).collect::<Vec<_>>());
        rs3(&mut r, "loop_v", &hs.iter().map(|h| h.loop_v).collect::<Vec<_>>());
        rs1(&mut r, "loop_u", &hs.iter().map(|h| h.loop_u).collect::<Vec<_>>());
        rs1(
            &mut r,
            "loop_alpha",
            &hs.iter().map(|h| h.loop_alpha).collect::<Vec<_>>(),
        );
        // the pair kicks' values, each as its velocity part and its u part
        type Of = fn(&HalfStep) -> crate::pair_kicks::Kick;
        let kicks: [(&str, Of); 4] = [
            ("half_pair_own", |h| h.pair_own),
            ("half_pair_rate", |h| h.pair_rate),
            ("half_pair_kick", |h| h.pair_kick),
            ("half_open_pairs", |h| h.open_pairs),
        ];
        for (name, of) in kicks {
            rs3(
                &mut r,
                name,
                &hs.iter().map(of).map(|k| [k[0], k[1], k[2]]).collect::<Vec<_>>(),
            );
            rs1(
                &mut r,
                &format!("{name}_u"),
                &hs.iter().map(|h| of(h)[3]).collect::<Vec<_>>(),
            );
        }
        rs1(
            &mut r,
            "half_pair_tick",
            &hs.iter().map(|h| h.pair_tick as f64).collect::<Vec<_>>(),
        );
        rs1(&mut r, "half_h0", &hs.iter().map(|h| h.h0).collect::<Vec<_>>());
        rs1(&mut r, "half_rho0", &hs.iter().map(|h| h.rho0).collect::<Vec<_>>());
    }
    r.set_attr("StateDigest", AttrValue::U64(dig.0.get()));
    fb.add_group(r.finish());

    fb.finish()
        .map_err(|e| format!("cannot encode the snapshot as HDF5: {e}"))
}

/// Write a snapshot atomically: the file is built in memory, written to `<path>.tmp`, synced,
/// and renamed to `path`. `list`: where the run's neighbour list came from
/// (`Workspace::list_origin`), for an exact restart.
#[allow(clippy::too_many_arguments)]
pub fn write_snapshot(
    path: &Path,
    p: &Particles,
    t: f64,
    step: u64,
    dim: usize,
    domain: &Domain,
    scene_text: &str,
    list: Option<ListOrigin<'_>>,
    stepping: Option<Stepping<'_>>,
) -> Result<(), String> {
    let bytes = snapshot_bytes(p, t, step, dim, domain, scene_text, list, stepping)
        .map_err(|e| format!("snapshot {}: {e}", path.display()))?;
    let tmp = tmp_path(path);
    let res = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    res.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot write snapshot {}: {e}", path.display())
    })
}

/// Read a snapshot written by `write_snapshot` (or any file with the same `Header` and
/// `PartType0` layout; without `RestartState` the derived fields are zero and `complete` is
/// false). Every failure names the file and what is wrong.
pub fn read_snapshot(path: &Path) -> Result<Snapshot, String> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read snapshot {name}: {e}"))?;
    // the reader reports malformed files as errors; a panic on some unforeseen corruption is
    // turned into an error as well
    match std::panic::catch_unwind(move || parse(bytes)) {
        Ok(r) => r.map_err(|e| format!("snapshot {name}: {e}")),
        Err(_) => Err(format!("snapshot {name}: the HDF5 structure is corrupt")),
    }
}

fn parse(bytes: Vec<u8>) -> Result<Snapshot, String> {
    if bytes.is_empty() {
        return Err("the file is empty".into());
    }
    if !hdf5_pure::is_hdf5_bytes(&bytes) {
        return Err("not an HDF5 file (no HDF5 signature)".into());
    }
    let len = bytes.len() as u64;
    let file = File::from_bytes(bytes).map_err(|e| format!("not a readable HDF5 file: {e}"))?;
    // as the HDF5 C library does: a file shorter than its superblock's end-of-file address
    // has been cut short
    let sb = file.superblock();
    let eof = sb.base_address.get().saturating_add(sb.eof_address);
    if eof > len {
        return Err(format!(
            "the file is truncated: it has {len} bytes but its HDF5 superblock says {eof}"
        ));
    }
    let header = file
        .group("Header")
        .map_err(|e| format!("no `Header` group ({e}); is it a snapshot?"))?;
    let attrs = header
        .attrs()
        .map_err(|e| format!("cannot read the `Header` attributes: {e}"))?;
    let t = attr_f64(&attrs, "Time")?;
    let step = attr_i64(&attrs, "Step")?;
    let dim = attr_i64(&attrs, "Dimension")?;
    if !(1..=3).contains(&dim) {
        return Err(format!("`Header/Dimension` is {dim}; it must be 1, 2 or 3"));
    }
    if step < 0 {
        return Err(format!("`Header/Step` is {step}; it must be zero or positive"));
    }
    let dim = dim as usize;
    let lo = attr_f64x3(&attrs, "BoxLo")?;
    let hi = attr_f64x3(&attrs, "BoxHi")?;
    let period = match attrs.get("BoundaryPeriod") {
        Some(_) => attr_f64x3(&attrs, "BoundaryPeriod")?,
        None => {
            // a file from elsewhere: periodic axes from `Periodic`, period = hi - lo
            let per = attrs.get("Periodic").and_then(|a| a.to_i64s()).unwrap_or_default();
            let mut l = [0.0; 3];
            for k in 0..3 {
                if per.get(k).copied().unwrap_or(0) != 0 {
                    l[k] = hi[k] - lo[k];
                }
            }
            l
        }
    };
    let mut lengths = [None; 3];
    for k in 0..3 {
        if !(period[k].is_finite() && period[k] >= 0.0) {
            return Err(format!("`Header/BoundaryPeriod` has {}", period[k]));
        }
        if period[k] > 0.0 {
            lengths[k] = Some(period[k]);
        }
    }
    let domain = Domain {
        bnd: Boundary::new(lengths),
        lo,
        hi,
    };
    let scene_text = match attrs.get("Scene") {
        Some(a) => a
            .as_str()
            .ok_or_else(|| format!("`Header/Scene` is a {}, not a string", a.type_name()))?
            .to_string(),
        None => String::new(),
    };

    let pt = file
        .group("PartType0")
        .map_err(|e| format!("no `PartType0` group ({e})"))?;
    let coords = pt
        .dataset("Coordinates")
        .map_err(|e| format!("no `PartType0/Coordinates` ({e})"))?;
    let shape = coords
        .shape()
        .map_err(|e| format!("cannot read the shape of `PartType0/Coordinates`: {e}"))?;
    if shape.len() != 2 || shape[1] != 3 {
        return Err(format!("`PartType0/Coordinates` has shape {shape:?}; expected (n, 3)"));
    }
    let n = shape[0] as usize;
    if let Ok(np) = attr_i64s(&attrs, "NumPart_ThisFile") {
        if np.first().copied() != Some(n as i64) {
            return Err(format!(
                "`Header/NumPart_ThisFile` says {:?} particles but `PartType0/Coordinates` holds {n}",
                np.first()
            ));
        }
    }
    let s1 = |g: &hdf5_pure::Group, gname: &str, name: &str| read_f64s(g, gname, name, n, None, false);
    let s3 =
        |g: &hdf5_pure::Group, gname: &str, name: &str| read_f64s(g, gname, name, n, Some(3), false).map(|v| to3(&v));

    // Gadget's name, or SWIFT's plural of version 1
    let named = |gadget: &'static str, swift: &'static str| {
        if pt.dataset(gadget).is_ok() {
            gadget
        } else {
            swift
        }
    };
    let mut p = Particles::new(
        s3(&pt, "PartType0", "Coordinates")?,
        s1(&pt, "PartType0", "Masses")?,
        s1(&pt, "PartType0", named("SmoothingLength", "SmoothingLengths"))?,
    );
    p.v = s3(&pt, "PartType0", "Velocities")?;
    p.u = s1(&pt, "PartType0", named("InternalEnergy", "InternalEnergies"))?;
    p.rho = s1(&pt, "PartType0", named("Density", "Densities"))?;
    p.bevol = s3(&pt, "PartType0", "MagneticFluxDensitiesPerDensity")?;
    p.psi_ev = s1(&pt, "PartType0", "CleaningField")?;
    p.c_h = s1(&pt, "PartType0", "CleaningSpeed")?;
    p.alpha = s1(&pt, "PartType0", "ViscosityParameters")?;
    p.p = s1(&pt, "PartType0", "Pressures")?;
    // files from other tools may carry no ids: then the rows' order stands for them
    if pt.dataset("ParticleIDs").is_ok() {
        p.id = read_ids(&pt, n)?;
    }

    let (mut list_x, mut list_h) = (Vec::new(), Vec::new());
    let mut stepping = None;
    let complete = match file.group("RestartState") {
        Err(_) => false,
        Ok(r) => {
            let g = "RestartState";
            // fields that a run does not use may be empty
            let s1 = |g: &hdf5_pure::Group, gname: &str, name: &str| read_f64s(g, gname, name, n, None, true);
            let s3 = |g: &hdf5_pure::Group, gname: &str, name: &str| {
                read_f64s(g, gname, name, n, Some(3), true).map(|v| to3(&v))
            };
            p.c_h = s1(&r, g, "c_h")?;
            p.alpha_ep = s1(&r, g, "alpha_ep")?;
            p.beta_ep = s1(&r, g, "beta_ep")?;
            p.omega = s1(&r, g, "omega")?;
            p.div_v = s1(&r, g, "div_v")?;
            p.curl_v = s3(&r, g, "curl_v")?;
            p.cs = s1(&r, g, "cs")?;
            p.b = s3(&r, g, "b")?;
            p.vwave = s1(&r, g, "vwave")?;
            p.psi = s1(&r, g, "psi")?;
            p.f_borve = s1(&r, g, "f_borve")?;
            p.alpha_b = s1(&r, g, "alpha_b")?;
            p.dvdt = s3(&r, g, "dvdt")?;
            p.dudt = s1(&r, g, "dudt")?;
            p.dbevol = s3(&r, g, "dbevol")?;
            p.div_b = s1(&r, g, "div_b")?;
            p.div_b_sym = s1(&r, g, "div_b_sym")?;
            p.grad_b = read_f64s(&r, g, "grad_b", n, Some(9), true)?
                .chunks_exact(9)
                .map(|c| c.try_into().unwrap())
                .collect();
            p.curl_b = s3(&r, g, "curl_b")?;
            p.drhodt = s1(&r, g, "drhodt")?;
            p.vsig_max = s1(&r, g, "vsig_max")?;
            // the potential: written by runs with self-gravity's field, else zeros
            if r.dataset("phi").is_ok() {
                p.phi = s1(&r, g, "phi")?;
            }
            if r.dataset("zeta").is_ok() {
                p.zeta = s1(&r, g, "zeta")?;
            }
            p.dpsi = s1(&r, g, "dpsi")?;
            p.dalpha = s1(&r, g, "dalpha")?;
            // files written before the h predictor had a second-order term have none: the
            // first step after the restart predicts h to first order
            if r.dataset("d2hdt2").is_ok() {
                p.d2hdt2 = s1(&r, g, "d2hdt2")?;
            }
            // and files written before the Cullen-Dehnen switch none of its values
            if r.dataset("alpha_loc").is_ok() {
                p.alpha_loc = s1(&r, g, "alpha_loc")?;
                p.ddivv_dt = s1(&r, g, "ddivv_dt")?;
            }
            // files written before the list's origin was kept have none: a fresh list
            if r.dataset("list_x").is_ok() {
                list_x = s3(&r, g, "list_x")?;
                list_h = s1(&r, g, "list_h")?;
                if list_x.is_empty() != list_h.is_empty() {
                    return Err("`RestartState/list_x` and `list_h` must both be empty or both full".into());
                }
            }
            if r.dataset("step_start").is_ok() {
                stepping = Some(read_stepping(&r, &p)?);
            }
            true
        }
    };
    verify_digest(&file, t, step as u64, dim, &domain, &scene_text)?;
    Ok(Snapshot {
        particles: p,
        t,
        step: step as u64,
        dim,
        domain,
        scene_text,
        complete,
        list_x,
        list_h,
        stepping,
    })
}

/// The time-step hierarchy and half steps of `RestartState` (files written before the
/// pair kicks have no planned ends and last evaluation's values: the ends and the particles'
/// values stand in, exact unless a particle was woken).
fn read_stepping(r: &hdf5_pure::Group, p: &Particles) -> Result<(Blocks, Vec<HalfStep>), String> {
    let n = p.len();
    let g = "RestartState";
    let s1 = |name: &str| read_f64s(r, g, name, n, None, false);
    let s3 = |name: &str| read_f64s(r, g, name, n, Some(3), false).map(|v| to3(&v));
    let block = read_f64s(r, g, "block", 3, None, false)?;
    let ticks = |name: &str| -> Result<Vec<u64>, String> {
        s1(name)?
            .into_iter()
            .map(|k| {
                (k >= 0.0 && k <= crate::blocks::TICKS as f64 && k.fract() == 0.0)
                    .then_some(k as u64)
                    .ok_or_else(|| format!("`{g}/{name}` holds {k}, not a tick of a block"))
            })
            .collect()
    };
    let level = s1("step_level")?
        .into_iter()
        .map(|l| {
            (l >= 0.0 && l <= crate::blocks::MAX_LEVEL as f64 && l.fract() == 0.0)
                .then_some(l as u8)
                .ok_or_else(|| format!("`{g}/step_level` holds {l}, not a level"))
        })
        .collect::<Result<Vec<u8>, String>>()?;
    let tick = block[2];
    if !(tick >= 0.0 && tick <= crate::blocks::TICKS as f64 && tick.fract() == 0.0 && block[1] >= 0.0) {
        return Err(format!(
            "`{g}/block` holds {block:?}, not a block's start, length and tick"
        ));
    }
    let end = ticks("step_end")?;
    let start = ticks("step_start")?;
    let planned = if r.dataset("step_planned").is_ok() {
        ticks("step_planned")?
    } else {
        end.clone()
    };
    let blocks = Blocks {
        t0: block[0],
        length: block[1],
        tick: tick as u64,
        start: start.clone(),
        end,
        level,
        planned,
    };
    let kept = r.dataset("loop_v").is_ok();
    let (loop_v, loop_u, loop_alpha) = if kept {
        (s3("loop_v")?, s1("loop_u")?, s1("loop_alpha")?)
    } else {
        (p.v.clone(), p.u.clone(), p.alpha.clone())
    };
    let kick = |name: &str| -> Result<Vec<crate::pair_kicks::Kick>, String> {
        if !kept {
            return Ok(vec![[0.0; 4]; n]);
        }
        let (v, u) = (s3(name)?, s1(&format!("{name}_u"))?);
        Ok(v.iter().zip(&u).map(|(v, &u)| [v[0], v[1], v[2], u]).collect())
    };
    let (pair_own, pair_rate, pair_kick) = (kick("half_pair_own")?, kick("half_pair_rate")?, kick("half_pair_kick")?);
    let open_pairs = kick("half_open_pairs")?;
    let pair_tick = if kept { ticks("half_pair_tick")? } else { start.clone() };
    let (h0, rho0) = if kept {
        (s1("half_h0")?, s1("half_rho0")?)
    } else {
        (p.h.clone(), p.rho.clone())
    };
    let (v, u, bevol, psi, alpha, hdot) = (
        s3("half_v")?,
        s1("half_u")?,
        s3("half_bevol")?,
        s1("half_psi")?,
        s1("half_alpha")?,
        s1("half_hdot")?,
    );
    let half = (0..n)
        .map(|a| HalfStep {
            v: v[a],
            u: u[a],
            bevol: bevol[a],
            psi: psi[a],
            alpha: alpha[a],
            hdot: hdot[a],
            loop_v: loop_v[a],
            loop_u: loop_u[a],
            loop_alpha: loop_alpha[a],
            pair_own: pair_own[a],
            pair_rate: pair_rate[a],
            pair_kick: pair_kick[a],
            pair_tick: pair_tick[a],
            open_pairs: open_pairs[a],
            h0: h0[a],
            rho0: rho0[a],
        })
        .collect();
    Ok((blocks, half))
}

/// The state read against `RestartState/StateDigest` (files of version 2 on carry one; the
/// version itself is an attribute, so a flip there makes the file an older one, whose
/// fields the reader then checks by their shapes):
/// every dataset of both groups, as stored, and the header's state.
fn verify_digest(file: &File, t: f64, step: u64, dim: usize, domain: &Domain, scene_text: &str) -> Result<(), String> {
    let version = file
        .group("Header")
        .ok()
        .and_then(|h| h.attrs().ok())
        .and_then(|a| a.get("SnapshotVersion").and_then(|v| v.as_i64()))
        .unwrap_or(1);
    if version < 2 {
        return Ok(());
    }
    // every file of version 2 on has its RestartState and its digest
    let corrupt =
        |what: &str| format!("{what} is missing, which every snapshot of version {version} has: the file is corrupt");
    let r = file
        .group("RestartState")
        .map_err(|_| corrupt("the `RestartState` group"))?;
    let attrs = r
        .attrs()
        .map_err(|e| format!("cannot read the `RestartState` attributes: {e}"))?;
    let want = attrs
        .get("StateDigest")
        .and_then(|a| a.as_u64())
        .ok_or_else(|| corrupt("`RestartState/StateDigest`"))?;
    let dig = Digest::of_header(t, step, dim, domain, scene_text);
    for gname in ["PartType0", "RestartState"] {
        let g = file.group(gname).map_err(|e| format!("no `{gname}` group ({e})"))?;
        let names = g.datasets().map_err(|e| format!("cannot list `{gname}`: {e}"))?;
        for name in names {
            let d = g
                .dataset(&name)
                .map_err(|e| format!("cannot open `{gname}/{name}`: {e}"))?;
            let dtype = d
                .dtype()
                .map_err(|e| format!("cannot read the type of `{gname}/{name}`: {e}"))?;
            match dtype {
                DType::U64 => {
                    let v = d.read_u64().map_err(|e| format!("cannot read `{gname}/{name}`: {e}"))?;
                    dig.add(gname, &name, v.into_iter());
                }
                _ => {
                    let v = d.read_f64().map_err(|e| format!("cannot read `{gname}/{name}`: {e}"))?;
                    dig.f64s(gname, &name, &v);
                }
            }
        }
    }
    if dig.0.get() != want {
        return Err("its contents do not match its digest (`RestartState/StateDigest`): the file is corrupt".into());
    }
    Ok(())
}

fn read_ids(g: &hdf5_pure::Group, n: usize) -> Result<Vec<u64>, String> {
    read_checked(
        g,
        "PartType0",
        "ParticleIDs",
        n,
        None,
        false,
        "64-bit integers",
        |d, t| match t {
            DType::U64 => Some(d.read_u64()),
            DType::I64 => Some(d.read_i64().map(|v| v.into_iter().map(|i| i as u64).collect())),
            _ => None,
        },
    )
}

fn to3(v: &[f64]) -> Vec<[f64; 3]> {
    v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// An f64 dataset of n rows (and `cols` columns), read exactly; with `may_be_empty`, zero
/// rows as well.
fn read_f64s(
    g: &hdf5_pure::Group,
    gname: &str,
    name: &str,
    n: usize,
    cols: Option<u64>,
    may_be_empty: bool,
) -> Result<Vec<f64>, String> {
    read_checked(g, gname, name, n, cols, may_be_empty, "64-bit floats", |d, t| {
        (t == DType::F64).then(|| d.read_f64())
    })
}

/// A dataset of n rows (and `cols` columns), its shape, element type and length checked;
/// with `may_be_empty`, zero rows as well. `read` reads the element types it takes (None
/// for any other), `expected` names them for the error.
#[allow(clippy::too_many_arguments)]
fn read_checked<T>(
    g: &hdf5_pure::Group,
    gname: &str,
    name: &str,
    n: usize,
    cols: Option<u64>,
    may_be_empty: bool,
    expected: &str,
    read: impl FnOnce(&hdf5_pure::Dataset, DType) -> Option<Result<Vec<T>, hdf5_pure::Error>>,
) -> Result<Vec<T>, String> {
    let full = format!("{gname}/{name}");
    let d = g.dataset(name).map_err(|e| format!("no `{full}` ({e})"))?;
    let shape = d
        .shape()
        .map_err(|e| format!("cannot read the shape of `{full}`: {e}"))?;
    let rows = if may_be_empty && shape.first() == Some(&0) {
        0
    } else {
        n as u64
    };
    let want: Vec<u64> = match cols {
        None => vec![rows],
        Some(c) => vec![rows, c],
    };
    if shape != want {
        return Err(format!("`{full}` has shape {shape:?}; expected {want:?}"));
    }
    let t = d
        .dtype()
        .map_err(|e| format!("cannot read the type of `{full}`: {e}"))?;
    let v = match read(&d, t.clone()) {
        Some(r) => r.map_err(|e| format!("cannot read `{full}`: {e}"))?,
        None => return Err(format!("`{full}` holds {t:?}; expected {expected}")),
    };
    let len = want.iter().product::<u64>() as usize;
    if v.len() != len {
        return Err(format!("`{full}` has {} values; expected {len}", v.len()));
    }
    Ok(v)
}

fn attr<'a>(attrs: &'a HashMap<String, AttrValue>, key: &str) -> Result<&'a AttrValue, String> {
    attrs
        .get(key)
        .ok_or_else(|| format!("the `Header` has no attribute `{key}`"))
}
fn attr_f64(attrs: &HashMap<String, AttrValue>, key: &str) -> Result<f64, String> {
    let a = attr(attrs, key)?;
    a.as_f64()
        .ok_or_else(|| format!("`Header/{key}` is a {}, not a number", a.type_name()))
}
fn attr_i64(attrs: &HashMap<String, AttrValue>, key: &str) -> Result<i64, String> {
    let a = attr(attrs, key)?;
    a.as_i64()
        .ok_or_else(|| format!("`Header/{key}` is a {}, not an integer", a.type_name()))
}
fn attr_i64s(attrs: &HashMap<String, AttrValue>, key: &str) -> Result<Vec<i64>, String> {
    let a = attr(attrs, key)?;
    a.to_i64s()
        .ok_or_else(|| format!("`Header/{key}` is a {}, not integers", a.type_name()))
}
fn attr_f64x3(attrs: &HashMap<String, AttrValue>, key: &str) -> Result<[f64; 3], String> {
    let a = attr(attrs, key)?;
    let v = a
        .to_f64s()
        .ok_or_else(|| format!("`Header/{key}` is a {}, not numbers", a.type_name()))?;
    if v.len() != 3 {
        return Err(format!("`Header/{key}` has {} values; expected 3", v.len()));
    }
    Ok([v[0], v[1], v[2]])
}

#[cfg(test)]
mod tests;
