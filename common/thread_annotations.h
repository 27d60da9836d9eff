#ifndef CANARY_COMMON_THREAD_ANNOTATIONS_H_
#define CANARY_COMMON_THREAD_ANNOTATIONS_H_

// Clang's thread-safety analysis (-Wthread-safety, on in the clang tree):
// which lock guards a member, which a function needs or must not hold. The
// locking rules are checked by the compiler, not kept in comments. Empty for
// other compilers.

#if defined(__clang__)
#define CANARY_THREAD_ANNOTATION(x) __attribute__((x))
#else
#define CANARY_THREAD_ANNOTATION(x)
#endif

#define CANARY_CAPABILITY(name) CANARY_THREAD_ANNOTATION(capability(name))
#define CANARY_SCOPED_CAPABILITY CANARY_THREAD_ANNOTATION(scoped_lockable)
#define CANARY_GUARDED_BY(x) CANARY_THREAD_ANNOTATION(guarded_by(x))
#define CANARY_PT_GUARDED_BY(x) CANARY_THREAD_ANNOTATION(pt_guarded_by(x))
#define CANARY_REQUIRES(...) \
  CANARY_THREAD_ANNOTATION(requires_capability(__VA_ARGS__))
#define CANARY_EXCLUDES(...) \
  CANARY_THREAD_ANNOTATION(locks_excluded(__VA_ARGS__))
#define CANARY_ACQUIRE(...) \
  CANARY_THREAD_ANNOTATION(acquire_capability(__VA_ARGS__))
#define CANARY_RELEASE(...) \
  CANARY_THREAD_ANNOTATION(release_capability(__VA_ARGS__))
#define CANARY_ACQUIRE_SHARED(...) \
  CANARY_THREAD_ANNOTATION(acquire_shared_capability(__VA_ARGS__))
#define CANARY_RELEASE_SHARED(...) \
  CANARY_THREAD_ANNOTATION(release_shared_capability(__VA_ARGS__))
#define CANARY_REQUIRES_SHARED(...) \
  CANARY_THREAD_ANNOTATION(requires_shared_capability(__VA_ARGS__))
#define CANARY_ACQUIRED_BEFORE(...) \
  CANARY_THREAD_ANNOTATION(acquired_before(__VA_ARGS__))
#define CANARY_RETURN_CAPABILITY(x) CANARY_THREAD_ANNOTATION(lock_returned(x))
#define CANARY_NO_THREAD_SAFETY_ANALYSIS \
  CANARY_THREAD_ANNOTATION(no_thread_safety_analysis)

#endif  // CANARY_COMMON_THREAD_ANNOTATIONS_H_
