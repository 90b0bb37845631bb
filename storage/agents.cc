// ServerStore: the agents table and the events audit log.
#include "storage/detail/rows.h"
#include "storage/detail/sqlite.h"
#include "storage/server_store.h"

namespace gaitopt::storage {

using detail::Statement;

Status ServerStore::UpsertAgent(const AgentRow& agent) {
  return db_->Run(
      "INSERT INTO agents (id, kind, host, pid, version, state, study, current_trial, connected, "
      "first_seen_unix_ms, last_seen_unix_ms, identity, identity_expires_unix_ms, authenticated) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?10, ?11, ?12, ?13) "
      "ON CONFLICT (id) DO UPDATE SET kind = ?2, host = ?3, pid = ?4, version = ?5, state = ?6, study = ?7, "
      "current_trial = ?8, connected = ?9, last_seen_unix_ms = ?10, identity = ?11, identity_expires_unix_ms = ?12, "
      "authenticated = ?13",
      agent.id, agent.kind, agent.host, agent.pid, agent.version, agent.state, agent.study, agent.current_trial,
      agent.connected, agent.last_seen_unix_ms, agent.identity, agent.identity_expires_unix_ms, agent.authenticated);
}

Status ServerStore::MarkAgentDisconnected(const std::string& agent_id, std::int64_t now_unix_ms) {
  return db_->Run("UPDATE agents SET connected = 0, state = 'gone', last_seen_unix_ms = ? WHERE id = ?", now_unix_ms,
                  agent_id);
}

Result<std::vector<AgentRow>> ServerStore::ListAgents() {
  Result<Statement*> query = db_->Bound(std::string("SELECT ") + detail::kAgentColumns + " FROM agents ORDER BY id");
  if (!query.ok()) return query.status();
  return detail::QueryAll(*query, detail::ReadAgent);
}

Status ServerStore::RecordEvent(const EventRow& event) { return InsertEvent(event); }

Status ServerStore::InsertEvent(const EventRow& event) {
  return db_->Run("INSERT INTO events (unix_ms, study_id, trial_id, agent_id, kind, detail) VALUES (?, ?, ?, ?, ?, ?)",
                  event.unix_ms, event.study_id, event.trial_id, event.agent_id, event.kind, event.detail);
}

Result<std::vector<EventRow>> ServerStore::Events(std::optional<std::int64_t> study_id) {
  Result<Statement*> query = db_->Bound(std::string("SELECT ") + detail::kEventColumns +
                                            " FROM events WHERE ?1 IS NULL OR study_id = ?1 ORDER BY id",
                                        study_id);
  if (!query.ok()) return query.status();
  return detail::QueryAll(*query, detail::ReadEvent);
}

}  // namespace gaitopt::storage
