//! Folding joint-free leaf bodies (the putter) into the moving body they
//! are welded to, like MuJoCo's `fusestatic`. The physics is unchanged
//! (same total mass, centre of mass and inertia), but the Rapier multibody
//! gets fewer links, and its per-step cost grows with the link count.
//! Geoms (the putter head's collision box) move with the inertia into the
//! body that carries them, at the same pose in the world.

use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_mjcf::mjcf_rs::body::{InertiaSpec, Inertial};
use rapier3d_mjcf::mjcf_rs::model::{BodyEntry, Model};
use rapier3d_mjcf::mjcf_rs::{self, glam};

/// Removes every body without a joint whose descendants have no joint
/// either and which hangs (through joint-free bodies) from a moving body,
/// folding its inertia and its geoms into that body. Other model parts do
/// not refer to these bodies in the arm's file (sites, sensors and
/// contacts are not carried over, so bodies with sites are kept).
pub(crate) fn fuse_static_leaves(model: &mut Model) {
    let n = model.bodies.len();
    let removable: Vec<bool> = (0..n).map(|id| is_fusable(model, id)).collect();
    for id in (0..n).rev() {
        if removable[id] {
            fold_into_parent(model, id);
        }
    }
    remove_bodies(model, &removable);
}

/// Takes each rotor (the body of one of the hinges `rotor_joints`) out of
/// the model, for the Rapier multibody of the links alone (docs/arm.md §1,
/// "the rotors"): the rotor's one child, its link, hangs from the rotor's
/// parent at the same rest pose, so its hinge turns by the link angle
/// `q = theta + phi`; the rotor's inertial rides on that parent (its
/// inertia about its own axis is the rotor state's, [`axis_inertia`]). The
/// link's range (the spring's deflection stops) is dropped: the rotor state
/// applies it. The actuators go too, as the arm drives its rotors itself.
pub(crate) fn fold_rotors(model: &mut Model, rotor_joints: &[String]) {
    let n = model.bodies.len();
    let mut removable = vec![false; n];
    for name in rotor_joints {
        let is_rotor = |e: &BodyEntry| e.body.joints.iter().any(|j| j.name.as_deref() == Some(name));
        let Some(rotor) = model.bodies.iter().position(is_rotor) else { continue };
        let children: Vec<usize> = (0..n).filter(|&c| model.bodies[c].parent == Some(rotor)).collect();
        let rotor_pose = model.bodies[rotor].body.pose;
        let parent = model.bodies[rotor].parent;
        for c in children {
            let child = &mut model.bodies[c];
            child.parent = parent;
            child.body.pose = rotor_pose * child.body.pose;
            child.body.joints.iter_mut().for_each(|j| j.range = None);
        }
        model.bodies[rotor].body.joints.clear();
        if parent != Some(0) {
            fold_into_parent(model, rotor);
        }
        removable[rotor] = true;
    }
    remove_bodies(model, &removable);
    model.actuators.clear();
}

/// The inertia of `inertial` (in its body's frame) about the line through
/// `point` along the unit `axis`, kg m^2.
pub(crate) fn axis_inertia(inertial: &Inertial, point: [f64; 3], axis: [f64; 3]) -> f64 {
    let m = MassFrame::from_inertial(inertial, &Isometry3::identity());
    let a = Vector3::from(axis);
    let arm = (m.com - Vector3::from(point)).cross(&a);
    a.dot(&(m.inertia * a)) + m.mass * arm.norm_squared()
}

/// Drops the bodies marked `removable`, renumbering the parents of the rest.
fn remove_bodies(model: &mut Model, removable: &[bool]) {
    let mut remap = vec![usize::MAX; removable.len()];
    let mut kept: Vec<BodyEntry> = Vec::with_capacity(removable.len());
    for (id, entry) in model.bodies.iter().enumerate() {
        if !removable[id] {
            remap[id] = kept.len();
            kept.push(entry.clone());
        }
    }
    for e in &mut kept {
        e.parent = e.parent.map(|p| remap[p]);
    }
    model.bodies = kept;
}

fn is_fusable(model: &Model, id: usize) -> bool {
    if id == 0 || !model.bodies[id].body.joints.is_empty() || has_jointed_descendant(model, id) {
        return false;
    }
    let body = &model.bodies[id].body;
    if !body.sites.is_empty() {
        return false;
    }
    let mut cur = model.bodies[id].parent;
    while let Some(p) = cur {
        if p == 0 {
            return false;
        }
        if !model.bodies[p].body.joints.is_empty() {
            return true;
        }
        cur = model.bodies[p].parent;
    }
    false
}

fn has_jointed_descendant(model: &Model, id: usize) -> bool {
    model
        .bodies
        .iter()
        .enumerate()
        .filter(|(_, e)| e.parent == Some(id))
        .any(|(c, e)| !e.body.joints.is_empty() || has_jointed_descendant(model, c))
}

/// Adds body `id`'s inertial and geoms (moved by its pose) to its parent's.
fn fold_into_parent(model: &mut Model, id: usize) {
    let Some(parent) = model.bodies[id].parent else { return };
    let body_pose = model.bodies[id].body.pose;
    let geoms: Vec<_> = model.bodies[id].body.geoms.drain(..).collect();
    for mut g in geoms {
        g.pose = body_pose * g.pose;
        if let Some(ft) = &mut g.fromto {
            let a = body_pose * glam::DVec3::new(ft[0], ft[1], ft[2]);
            let b = body_pose * glam::DVec3::new(ft[3], ft[4], ft[5]);
            *ft = [a.x, a.y, a.z, b.x, b.y, b.z];
        }
        model.bodies[parent].body.geoms.push(g);
    }
    let pose = iso(&body_pose);
    let Some(child) = model.bodies[id].body.inertial.clone() else { return };
    let child = MassFrame::from_inertial(&child, &pose);
    let merged = match &model.bodies[parent].body.inertial {
        Some(p) => MassFrame::from_inertial(p, &Isometry3::identity()).merge(&child),
        None => child,
    };
    model.bodies[parent].body.inertial = Some(merged.into_inertial());
}

/// Mass, centre of mass and inertia about the centre of mass, all in one frame.
struct MassFrame {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

impl MassFrame {
    fn from_inertial(i: &Inertial, pose: &Isometry3<f64>) -> Self {
        let frame = pose * iso(&i.pose);
        let r = frame.rotation.to_rotation_matrix().into_inner();
        let local = match &i.inertia {
            InertiaSpec::Diagonal(d) => Matrix3::from_diagonal(&Vector3::new(d[0], d[1], d[2])),
            InertiaSpec::Full(f) => Matrix3::new(f[0], f[3], f[4], f[3], f[1], f[5], f[4], f[5], f[2]),
        };
        MassFrame { mass: i.mass, com: frame.translation.vector, inertia: r * local * r.transpose() }
    }

    fn merge(&self, o: &MassFrame) -> MassFrame {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return MassFrame { mass: 0.0, com: self.com, inertia: self.inertia + o.inertia };
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let shift = |m: f64, c: Vector3<f64>| {
            let d = c - com;
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m
        };
        let inertia = self.inertia + shift(self.mass, self.com) + o.inertia + shift(o.mass, o.com);
        MassFrame { mass, com, inertia }
    }

    fn into_inertial(self) -> Inertial {
        let i = &self.inertia;
        Inertial {
            pose: mjcf_rs::Pose::from_translation(glam::DVec3::new(self.com.x, self.com.y, self.com.z)),
            mass: self.mass,
            inertia: InertiaSpec::Full([i[(0, 0)], i[(1, 1)], i[(2, 2)], i[(0, 1)], i[(0, 2)], i[(1, 2)]]),
        }
    }
}

fn iso(p: &mjcf_rs::Pose) -> Isometry3<f64> {
    let r = p.rotation;
    let q = UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z));
    let t = p.translation;
    Isometry3::from_parts(Translation3::new(t.x, t.y, t.z), q)
}
