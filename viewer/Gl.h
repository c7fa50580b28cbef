/// @file Gl.h
/// @brief OpenGL 3.3 core declarations (GLVND's libOpenGL exports every core function, so
/// no loader is needed, in a window or headless).
#pragma once

#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>
