/* GL for the renderers that draw with it (slicer.c): a table of context
 * back ends, one file each (gl_osmesa.c), and the GL entry points trex
 * calls, loaded at run time.
 *
 * Nothing of GL is linked: the first renderer that asks opens the
 * back end's library (dlopen) and loads the entry points through it, so
 * a run that never draws with GL never loads it, and a machine without
 * the library says so in one line and keeps the ray caster.
 *
 * Threads: a context is current in at most one thread at a time; the
 * renderer makes one per render worker, all sharing one root context's
 * objects (textures, programs). */
#ifndef TREX_GL_PRIV_H
#define TREX_GL_PRIV_H

#include <stddef.h>

#include <GL/glcorearb.h>

struct trex_glctx_ops {
    const char *name;
    /* Open the library (once per process; later calls return the first
     * answer).  0, or -ENOSYS with why filled ("libOSMesa.so.8: cannot
     * open shared object file"). */
    int (*open)(char *why, size_t len);
    /* A context sharing objects with `share` (NULL: a root).  NULL on
     * failure, with why filled. */
    void *(*create)(void *share, char *why, size_t len);
    /* Make ctx current in the calling thread (NULL: none).  0 or -EIO. */
    int (*make_current)(void *ctx);
    void (*destroy)(void *ctx);
    /* A GL entry point, once open. */
    void (*(*proc)(const char *name))(void);
    /* Where it draws, once open ("EGL device 0 (NVIDIA)"); optional. */
    const char *(*device)(void);
};

extern const struct trex_glctx_ops trex_glctx_osmesa;
#ifdef TREX_HAVE_EGL
extern const struct trex_glctx_ops trex_glctx_egl;
#endif

/* The GL entry points trex uses: X(type, name). */
#define TREX_GL_FUNCS(X)                                                                       \
    X(PFNGLGETERRORPROC, GetError)                                                             \
    X(PFNGLGETINTEGERVPROC, GetIntegerv)                                                       \
    X(PFNGLGETSTRINGPROC, GetString)                                                           \
    X(PFNGLVIEWPORTPROC, Viewport)                                                             \
    X(PFNGLENABLEPROC, Enable)                                                                 \
    X(PFNGLDISABLEPROC, Disable)                                                               \
    X(PFNGLBLENDFUNCPROC, BlendFunc)                                                           \
    X(PFNGLBLENDEQUATIONPROC, BlendEquation)                                                   \
    X(PFNGLCLEARCOLORPROC, ClearColor)                                                         \
    X(PFNGLCLEARPROC, Clear)                                                                   \
    X(PFNGLREADPIXELSPROC, ReadPixels)                                                         \
    X(PFNGLPIXELSTOREIPROC, PixelStorei)                                                       \
    X(PFNGLFINISHPROC, Finish)                                                                 \
    X(PFNGLGENTEXTURESPROC, GenTextures)                                                       \
    X(PFNGLDELETETEXTURESPROC, DeleteTextures)                                                 \
    X(PFNGLBINDTEXTUREPROC, BindTexture)                                                       \
    X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                                                   \
    X(PFNGLTEXPARAMETERIPROC, TexParameteri)                                                   \
    X(PFNGLTEXIMAGE2DPROC, TexImage2D)                                                         \
    X(PFNGLTEXIMAGE3DPROC, TexImage3D)                                                         \
    X(PFNGLTEXSUBIMAGE3DPROC, TexSubImage3D)                                                   \
    X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                                               \
    X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                                         \
    X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                                               \
    X(PFNGLFRAMEBUFFERTEXTURE2DPROC, FramebufferTexture2D)                                     \
    X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)                                 \
    X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers)                                             \
    X(PFNGLDELETERENDERBUFFERSPROC, DeleteRenderbuffers)                                       \
    X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)                                             \
    X(PFNGLRENDERBUFFERSTORAGEPROC, RenderbufferStorage)                                       \
    X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer)                               \
    X(PFNGLSTENCILFUNCPROC, StencilFunc)                                                       \
    X(PFNGLSTENCILOPPROC, StencilOp)                                                           \
    X(PFNGLCOLORMASKPROC, ColorMask)                                                           \
    X(PFNGLCLEARSTENCILPROC, ClearStencil)                                                     \
    X(PFNGLTEXSUBIMAGE2DPROC, TexSubImage2D)                                                   \
    X(PFNGLDRAWARRAYSPROC, DrawArrays)                                                         \
    X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                                               \
    X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                                         \
    X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                                               \
    X(PFNGLGENBUFFERSPROC, GenBuffers)                                                         \
    X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                                                   \
    X(PFNGLBINDBUFFERPROC, BindBuffer)                                                         \
    X(PFNGLBUFFERDATAPROC, BufferData)                                                         \
    X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                                       \
    X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)                               \
    X(PFNGLMULTIDRAWARRAYSPROC, MultiDrawArrays)                                               \
    X(PFNGLCREATESHADERPROC, CreateShader)                                                     \
    X(PFNGLSHADERSOURCEPROC, ShaderSource)                                                     \
    X(PFNGLCOMPILESHADERPROC, CompileShader)                                                   \
    X(PFNGLGETSHADERIVPROC, GetShaderiv)                                                       \
    X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                                             \
    X(PFNGLDELETESHADERPROC, DeleteShader)                                                     \
    X(PFNGLCREATEPROGRAMPROC, CreateProgram)                                                   \
    X(PFNGLATTACHSHADERPROC, AttachShader)                                                     \
    X(PFNGLLINKPROGRAMPROC, LinkProgram)                                                       \
    X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                                                     \
    X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                                           \
    X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                                                   \
    X(PFNGLUSEPROGRAMPROC, UseProgram)                                                         \
    X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                                         \
    X(PFNGLUNIFORM1IPROC, Uniform1i)                                                           \
    X(PFNGLUNIFORM1FPROC, Uniform1f)                                                           \
    X(PFNGLUNIFORM2IPROC, Uniform2i)                                                           \
    X(PFNGLUNIFORM3FPROC, Uniform3f)                                                           \
    X(PFNGLUNIFORM3IPROC, Uniform3i)                                                           \
    X(PFNGLUNIFORM4FVPROC, Uniform4fv)                                                         \
    X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)                                             \
    X(PFNGLGENQUERIESPROC, GenQueries)                                                         \
    X(PFNGLDELETEQUERIESPROC, DeleteQueries)                                                   \
    X(PFNGLBEGINQUERYPROC, BeginQuery)                                                         \
    X(PFNGLENDQUERYPROC, EndQuery)                                                             \
    X(PFNGLGETQUERYOBJECTUI64VPROC, GetQueryObjectui64v)

struct trex_gl {
#define TREX_GL_MEMBER(type, name) type name;
    TREX_GL_FUNCS(TREX_GL_MEMBER)
#undef TREX_GL_MEMBER
};

/* Open back end `ops` and load the entry points into gl (once per
 * process per back end).  0, or -ENOSYS with e naming the library. */
struct trex_err;
int trex_gl_load(const struct trex_glctx_ops *ops, struct trex_gl *gl, struct trex_err *e);

/* The back end to draw with, opened and loaded: TREX_GL=egl or osmesa
 * asks for one; else EGL when it finds a GPU, else OSMesa.  0 with *ops
 * set, -ENOSYS with e saying why (the OSMesa back end's reason when
 * neither opens), -EINVAL for a TREX_GL that names none. */
int trex_gl_choose(const struct trex_glctx_ops **ops, struct trex_gl *gl, struct trex_err *e);

#endif
