// header_umbrella.c compiled as C++: xsq/xsq.h alone declares no plugin-author name.
#include "header_umbrella.c"
