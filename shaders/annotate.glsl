// Annotations over a composed image: the overlay (rgb, coverage in a) that Annotate drew
// with the font renderer, laid over the image by its coverage.
#include "lib/fullscreen.glsl"

#if defined FRAGMENT_SHADER
uniform sampler2D t_image;
uniform sampler2D t_overlay;
uniform vec2 u_size;
in vec2 v_uv;
layout(location = 0) out vec4 f_color;
void main() {
    vec2 uv = gl_FragCoord.xy / u_size;
    vec4 img = texture(t_image, uv);
    vec4 o = texture(t_overlay, uv);
    f_color = vec4(mix(img.rgb, o.rgb, o.a), max(img.a, o.a));
}
#endif
