// A shared library opened with dlopen on first use instead of linked: for
// the dependencies only some commands need (libcrypto for the hashes,
// matio for the .mat export), whose loading would otherwise cost every hsd
// process's start-up. Internal to hsd.
#ifndef HSD_MODEL_INTERNAL_SHARED_LIBRARY_H_
#define HSD_MODEL_INTERNAL_SHARED_LIBRARY_H_

#include <dlfcn.h>

#include <string>

namespace hsd::internal {

class SharedLibrary {
 public:
  // Opens soname; never closed, so that the functions resolved from it
  // stay valid for the process's life.
  explicit SharedLibrary(const char* soname)
      : soname_(soname), handle_(dlopen(soname, RTLD_NOW | RTLD_LOCAL)) {
    if (handle_ == nullptr) {
      const char* why = dlerror();
      error_ = why != nullptr ? why : std::string("cannot open ") + soname;
    }
  }

  // *f = the function `name`, or nullptr; the first failure, to open the
  // library or to find a function, is kept in error().
  template <typename F>
  void Resolve(const char* name, F* f) {
    *f = handle_ != nullptr ? reinterpret_cast<F>(dlsym(handle_, name))
                            : nullptr;
    if (*f == nullptr && error_.empty()) {
      error_ = std::string("no ") + name + " in " + soname_;
    }
  }

  // Empty when the library opened and every function resolved.
  const std::string& error() const { return error_; }

 private:
  const char* soname_;
  void* handle_;
  std::string error_;
};

}  // namespace hsd::internal

#endif  // HSD_MODEL_INTERNAL_SHARED_LIBRARY_H_
