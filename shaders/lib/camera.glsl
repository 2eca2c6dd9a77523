// Camera uniforms shared by the deferred passes.
uniform mat4 u_view;       // world -> eye
uniform mat4 u_proj;       // eye -> clip
uniform vec2 u_size;       // framebuffer size in pixels
