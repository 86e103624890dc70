#version 450
// Warp mesh: eye-local NDC position and three UV sets, passed through. The
// r^2 cutoff is applied per fragment from gl_FragCoord (warp_mesh.frag),
// exactly as the reference does; fewer interpolants also make the mesh
// cheaper to set up and shade on lavapipe.
layout(location = 0) in vec2 in_pos;
layout(location = 1) in vec2 in_uv_r;
layout(location = 2) in vec2 in_uv_g;
layout(location = 3) in vec2 in_uv_b;

layout(location = 0) out vec2 uv_r;
layout(location = 1) out vec2 uv_g;
layout(location = 2) out vec2 uv_b;

void main()
{
    gl_Position = vec4(in_pos, 0.0, 1.0);
    uv_r = in_uv_r;
    uv_g = in_uv_g;
    uv_b = in_uv_b;
}
