// Stipples as GL points (paper §3.3): round, screen-aligned dots at framebuffer pixel
// positions, anti-aliased at the rim, kept only where the plane mask holds the dot's
// plane's gray id (the paper's stencil test).
#if defined VERTEX_SHADER
uniform vec2 u_size;
uniform float u_diameter;       // framebuffer px
in vec2 a_position;             // framebuffer px, origin bottom left
in float a_code;                // the plane's gray id, 0..255
flat out float v_code;
void main() {
    v_code = a_code;
    gl_Position = vec4(a_position / u_size * 2.0 - 1.0, 0.0, 1.0);
    gl_PointSize = u_diameter + 2.0;
}
#endif

#if defined FRAGMENT_SHADER
uniform sampler2D t_mask;
uniform float u_diameter;
flat in float v_code;
layout(location = 0) out float f_ink;
void main() {
    float code = floor(texelFetch(t_mask, ivec2(gl_FragCoord.xy), 0).r * 255.0 + 0.5);
    if (code != v_code) discard;
    float d = length(gl_PointCoord - 0.5) * (u_diameter + 2.0);
    // a one-pixel ramp around radius r covers pi r^2 + pi/12: centre it on sqrt(r^2 - 1/12)
    // so each dot puts exactly the ink of a disc of the set diameter on the paper
    float r = u_diameter * 0.5;
    float coverage = clamp(sqrt(max(r * r - 1.0 / 12.0, 0.0)) + 0.5 - d, 0.0, 1.0);
    if (coverage <= 0.0) discard;
    f_ink = coverage;
}
#endif
