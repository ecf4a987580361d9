/* libxsq similarity plugin ABI, under its old spelling: this header only includes
 * xsq/sys/plugin.h, where the plugin author's declarations now live (as libgit2 keeps its
 * implementers' headers under git2/sys/). Plugins written against xsq/plugin.h keep compiling
 * unchanged; new code includes "xsq/sys/plugin.h". Kept for as long as the plugin ABI's major is
 * 1. */
#ifndef XSQ_PLUGIN_H
#define XSQ_PLUGIN_H

#include "xsq/sys/plugin.h"

#endif
