// AUV_NONBLOCKING: marks a function that must not block, allocate, lock or make a blocking system
// call once the loop runs (the control loop's poll() and step()). With clang 20 or later it is
// [[clang::nonblocking]], which RealtimeSanitizer (-fsanitize=realtime, preset rtsan) checks at run
// time: any malloc/free, lock or blocking syscall reached from such a function is reported with
// its stack and stops the program. With g++ (and older clang) it expands to nothing.
// Place it after the parameter list of the declaration:  void step(TimeNs now) AUV_NONBLOCKING;
#pragma once

#if defined(__clang__) && defined(__has_cpp_attribute)
#if __has_cpp_attribute(clang::nonblocking)
#define AUV_NONBLOCKING [[clang::nonblocking]]
#endif
#endif
#ifndef AUV_NONBLOCKING
#define AUV_NONBLOCKING
#endif
