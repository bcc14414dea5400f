// A mutex, its scoped lock and a condition variable that clang's thread-safety analysis
// understands (ABSL_GUARDED_BY members, checked by scripts/thread-safety.sh) and that
// ThreadSanitizer sees through (they are std::mutex and std::condition_variable, whose pthread
// calls TSan intercepts). absl::Mutex is annotated too, but Debian's Abseil is not built for
// TSan, so its lock-free fast path would be reported as races (scripts/tsan.sh).
#ifndef ASTROCONV_CORE_BASE_MUTEX_H_
#define ASTROCONV_CORE_BASE_MUTEX_H_

#include <condition_variable>
#include <mutex>

#include "absl/base/thread_annotations.h"

namespace astroconv {

class ABSL_LOCKABLE Mutex {
 public:
  void Lock() ABSL_EXCLUSIVE_LOCK_FUNCTION() { mu_.lock(); }
  void Unlock() ABSL_UNLOCK_FUNCTION() { mu_.unlock(); }

 private:
  friend class CondVar;
  std::mutex mu_;
};

// Holds `mu` for its scope.
class ABSL_SCOPED_LOCKABLE MutexLock {
 public:
  explicit MutexLock(Mutex* mu) ABSL_EXCLUSIVE_LOCK_FUNCTION(mu) : mu_(mu) { mu_->Lock(); }
  ~MutexLock() ABSL_UNLOCK_FUNCTION() { mu_->Unlock(); }
  MutexLock(const MutexLock&) = delete;
  MutexLock& operator=(const MutexLock&) = delete;

 private:
  Mutex* mu_;
};

class CondVar {
 public:
  // Releases `mu` (held by the caller) while it waits, and holds it again on return; may wake
  // spuriously, so callers wait in a loop on their condition.
  void Wait(Mutex* mu) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
    std::unique_lock<std::mutex> lock(mu->mu_, std::adopt_lock);
    cv_.wait(lock);
    lock.release();
  }
  void Signal() { cv_.notify_one(); }
  void SignalAll() { cv_.notify_all(); }

 private:
  std::condition_variable cv_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_BASE_MUTEX_H_
