// For the core services' tests: a real station database in a fresh
// directory, and a way to make it refuse writes (a trigger added from a
// second connection, as a full or failing disk would refuse them) and take
// them again.
#ifndef CANARY_SERVER_CORE_TESTING_TEMP_STORE_H_
#define CANARY_SERVER_CORE_TESTING_TEMP_STORE_H_

#include <filesystem>
#include <optional>
#include <string>

#include "storage/station_store.h"

namespace canary::server::testing {

class TempStore {
 public:
  // A fresh database under the system's temporary directory, named after
  // the running test. Fails the test if it cannot be opened.
  TempStore();
  ~TempStore();
  TempStore(const TempStore&) = delete;
  TempStore& operator=(const TempStore&) = delete;

  storage::StationStore& store() { return *store_; }
  storage::StationStore* operator->() { return &*store_; }
  const std::string& path() const { return path_; }

  // Every INSERT and UPDATE on 'table' fails with 'message' until Allow.
  void Refuse(const std::string& table,
              const std::string& message = "disk on fire");
  void Allow(const std::string& table);

 private:
  std::filesystem::path dir_;
  std::string path_;
  std::optional<storage::StationStore> store_;
};

}  // namespace canary::server::testing

#endif  // CANARY_SERVER_CORE_TESTING_TEMP_STORE_H_
