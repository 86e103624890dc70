#version 450
// Hidden-area mesh (eye-image NDC), drawn into the stencil only.
layout(location = 0) in vec2 in_pos;
void main()
{
    gl_Position = vec4(in_pos, 0.0, 1.0);
}
