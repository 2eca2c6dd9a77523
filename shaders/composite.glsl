// Lay one ink layer over the picture: ink colour where the mask says, paper elsewhere.
// With u_cut, the layer is a cutting-plane mask: paper colour over every cut face (§3.4).
#include "lib/fullscreen.glsl"

#if defined FRAGMENT_SHADER
uniform sampler2D t_ink;     // coverage, 1 = ink
uniform vec3 u_ink;
uniform vec3 u_paper;
uniform bool u_cut;
uniform vec2 u_size;
in vec2 v_uv;
layout(location = 0) out vec4 f_color;
void main() {
    float a = texture(t_ink, gl_FragCoord.xy / u_size).r;
    if (u_cut) {
        f_color = vec4(u_paper, a > 0.5 / 255.0 ? 1.0 : 0.0);
        return;
    }
    f_color = vec4(u_ink, a);    // blended over the paper with (SRC_ALPHA, ONE_MINUS_SRC_ALPHA)
}
#endif
