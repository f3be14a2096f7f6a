#pragma once
// Desktop GL 4.5 core declarations for gpu/ sources only (never included by a public header):
// the prototypes resolve against libOpenGL, glvnd's vendor-neutral GL dispatch library.
#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>
