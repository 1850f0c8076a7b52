#pragma once
// The store's design maps (Store::design_maps(); schema version 13, docs/design-curves.md
// "Stored maps"): each bed's apparent-mass map, as `granudamp characterise` wrote it, under
// its identity (the hash of the bed, the engine version and the grid, made by the sweeper:
// sweeper/design_curves/maps.hpp). The map's meaning is the engine's; this keeps the rows.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "results/store_part.hpp"

namespace granudamp::results {

struct StoredMap {
  std::int64_t map_id = 0;
  std::string identity;        // hex SHA-256 of bed, engine version and grid
  std::string engine_version;  // the engine that characterised the bed
  std::string map_json;        // the map document, byte for byte as it was put
  double created_unix_s = 0;
};

// A characterisation asked for over HTTP (table map_requests): the bed's canonical rig
// scene and the grid as JSON, run by the server one at a time.
struct MapRequest {
  std::int64_t request_id = 0;
  std::string identity, bed_json, grid_json;
  std::string status;  // queued, running, succeeded, failed
  std::int64_t map_id = 0;  // once succeeded
  std::string error;        // once failed
  double created_unix_s = 0, started_unix_s = 0, finished_unix_s = 0;  // 0: not yet
};

class DesignMaps : public internal::StorePart {
 public:
  // Stores `map_json` under `identity`, or finds the map already stored under it (which is
  // kept: maps with one identity are of one bed on one grid by one engine). Returns its id
  // and whether this call stored it. One transaction.
  struct Put {
    std::int64_t map_id = 0;
    bool stored = false;
  };
  Put put(const std::string& identity, const std::string& engine_version,
          const std::string& map_json);
  // The map, its document checked against its SHA-256 (StoreError, damaged, if a byte
  // changed on disk); nullopt if there is none with that id or identity.
  std::optional<StoredMap> map(std::int64_t map_id);
  std::optional<StoredMap> map_with_identity(const std::string& identity);
  // At most `limit` maps with ids above `after_id`, in id order: a page of a listing.
  std::vector<StoredMap> maps_after(std::int64_t after_id, int limit);

  // Queues a characterisation of `bed_json` on `grid_json`, or finds the queued or running
  // one with the same identity. Returns its id and whether this call queued it.
  struct Queued {
    std::int64_t request_id = 0;
    bool queued = false;
  };
  Queued queue_request(const std::string& identity, const std::string& bed_json,
                       const std::string& grid_json);
  std::optional<MapRequest> request(std::int64_t request_id);
  // The oldest queued request, now running; nullopt if none is queued.
  std::optional<MapRequest> claim_request();
  // A running request's end: the map it made, or why it failed.
  void finish_request(std::int64_t request_id, std::int64_t map_id);
  void fail_request(std::int64_t request_id, const std::string& error);
  // Running requests back to queued: those of a server that stopped (or died) running them.
  void requeue_requests();

 private:
  friend class Store;
  using StorePart::StorePart;
};

}  // namespace granudamp::results
