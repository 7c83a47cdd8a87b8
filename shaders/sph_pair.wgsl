// The terms of Müller et al. 2003 that every GPU solver sums over a particle's neighbours, so
// that the quadtree's traversal and the grid's cell loop compute them identically (CPU twin:
// src/sph.rs). Constants come in as arguments: each solver keeps them in its own parameters.

// Equation of state: p = k (rho - rho0), raised to zero when `clamp` is set.
fn sph_pressure(rho: f32, gas_stiffness: f32, rest_density: f32, clamp: u32) -> f32 {
    var p = gas_stiffness * (rho - rest_density);
    if clamp != 0u {
        p = max(p, 0.0);
    }
    return p;
}

// The poly6 term (h² − r²)³ of one neighbour at squared distance r2.
fn sph_density_term(radius_squared: f32, r2: f32) -> f32 {
    let w = radius_squared - r2;
    return w * w * w;
}

// Pressure (spiky gradient) and viscosity (its Laplacian) force of one neighbour at offset
// `delta` (own position minus the neighbour's), squared distance r2, before division by the
// particle's own density.
fn sph_force_term(
    support_radius: f32,
    r2: f32,
    delta: vec3<f32>,
    own_pressure: f32,
    other_pressure: f32,
    other_density: f32,
    velocity_difference: vec3<f32>,
    particle_mass: f32,
    spiky_gradient: f32,
    viscosity: f32,
    viscosity_laplacian: f32,
) -> vec3<f32> {
    let r = sqrt(r2);
    let falloff = support_radius - r;
    var force = vec3<f32>(0.0);
    if r > 0.0 {
        let scale = particle_mass * (own_pressure + other_pressure)
            / (2.0 * other_density) * spiky_gradient * falloff * falloff / r;
        force += scale * delta;
    }
    let damping = viscosity * particle_mass / other_density * viscosity_laplacian * falloff;
    return force + damping * velocity_difference;
}

// The mirror walls (src/sph.rs, WallModel::Mirror): the fluid at rest mirrored beyond each
// wall of the tank, integrated exactly over the half-space. The share of the poly6 support
// beyond a wall at distance d, and the spiky kernel integrated over the wall plane.
fn sph_wall_density_share(distance: f32, support_radius: f32) -> f32 {
    let u = clamp(distance / support_radius, 0.0, 1.0);
    let u2 = u * u;
    let antiderivative = u * (1.0 + u2 * (-4.0 / 3.0 + u2 * (6.0 / 5.0 + u2 * (-4.0 / 7.0 + u2 / 9.0))));
    return 315.0 / 256.0 * (128.0 / 315.0 - antiderivative);
}

fn sph_wall_force_share(distance: f32, support_radius: f32) -> f32 {
    let s = 1.0 - clamp(distance / support_radius, 0.0, 1.0);
    let s4 = s * s * s * s;
    return 30.0 / support_radius * (s4 / 4.0 - s4 * s / 5.0);
}

// The walls' density at p.
fn sph_wall_density(p: vec3<f32>, low: vec3<f32>, high: vec3<f32>, support_radius: f32, rest_density: f32) -> f32 {
    var share = 0.0;
    for (var axis = 0; axis < 3; axis++) {
        share += sph_wall_density_share(p[axis] - low[axis], support_radius);
        share += sph_wall_density_share(high[axis] - p[axis], support_radius);
    }
    return rest_density * share;
}

// The walls' pressure force at p (divide by the density).
fn sph_wall_force(p: vec3<f32>, low: vec3<f32>, high: vec3<f32>, support_radius: f32, pressure: f32) -> vec3<f32> {
    var push = vec3<f32>(0.0);
    for (var axis = 0; axis < 3; axis++) {
        push[axis] = pressure * (sph_wall_force_share(p[axis] - low[axis], support_radius)
            - sph_wall_force_share(high[axis] - p[axis], support_radius));
    }
    return push;
}
