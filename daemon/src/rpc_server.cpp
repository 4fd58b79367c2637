#include "thermoform/daemon_core/rpc_server.hpp"

#include <fmt/format.h>
#include <grp.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <asio/write.hpp>
#include <system_error>

namespace thermoform::daemon_core {

using protocol::ErrorCode;
using protocol::Json;
using protocol::RpcError;

ClientSession::ClientSession(asio::local::stream_protocol::socket socket, Handler& handler,
                             std::size_t max_queue_bytes, std::function<void(ClientSession&)> on_close)
    : socket_(std::move(socket)),
      handler_(handler),
      max_queue_bytes_(max_queue_bytes),
      on_close_(std::move(on_close)),
      splitter_(
          [this](std::string_view line) { handle_line(line); },
          [this] {
            send(protocol::make_error(nullptr, ErrorCode::invalid_request,
                                      fmt::format("message longer than {} bytes", protocol::max_line_bytes)));
          })
{
}

void ClientSession::start()
{
  read_more();
}

void ClientSession::read_more()
{
  socket_.async_read_some(asio::buffer(read_buffer_),
                          [self = shared_from_this()](const std::error_code& ec, std::size_t n) {
                            if (ec || self->closed_) {
                              self->close();
                              return;
                            }
                            self->splitter_.feed(std::string_view(self->read_buffer_.data(), n));
                            if (!self->closed_) {
                              self->read_more();
                            }
                          });
}

void ClientSession::handle_line(std::string_view line)
{
  if (closed_) {
    return;
  }
  std::optional<Json> id;
  try {
    const auto request = protocol::parse_request(line);
    id = request.id;
    current_id_ = id;
    deferred_ = false;
    Json result = handler_(*this, request);
    if (id && !deferred_) {
      send(protocol::make_result(*id, result));
    }
  } catch (const RpcError& e) {
    if (id || e.code() == ErrorCode::parse_error || e.code() == ErrorCode::invalid_request) {
      send_error(id, e);
    }
  } catch (const std::exception& e) {
    spdlog::error("internal error answering a request: {}", e.what());
    if (id) {
      send(protocol::make_error(*id, ErrorCode::internal_error, e.what()));
    }
  }
  current_id_.reset();
}

void ClientSession::send_error(const std::optional<Json>& id, const RpcError& e)
{
  Json reply_id =
      id ? *id : (e.data().is_object() && e.data().contains("id") ? e.data()["id"] : Json(nullptr));
  Json data = e.data().is_object() && e.data().contains("field") ? e.data() : Json(nullptr);
  send(protocol::make_error(reply_id, e.code(), e.what(), data));
}

DeferredReply ClientSession::defer()
{
  deferred_ = true;
  return DeferredReply(weak_from_this(), current_id_);
}

DeferredReply::DeferredReply(std::weak_ptr<ClientSession> session, std::optional<Json> id)
    : session_(std::move(session)), id_(std::move(id)), sent_(std::make_shared<bool>(false))
{
}

void DeferredReply::result(const Json& value) const
{
  if (!sent_ || *sent_) {
    return;
  }
  *sent_ = true;
  auto session = session_.lock();
  if (session && id_) {
    session->send(protocol::make_result(*id_, value));
  }
}

void DeferredReply::error(const RpcError& error) const
{
  if (!sent_ || *sent_) {
    return;
  }
  *sent_ = true;
  auto session = session_.lock();
  if (session && id_) {
    session->send_error(id_, error);
  }
}

void ClientSession::send(std::string line)
{
  if (closed_) {
    return;
  }
  if (queued_bytes_ + line.size() > max_queue_bytes_) {
    spdlog::warn("client does not read its replies ({} bytes queued): disconnecting it", queued_bytes_);
    close();
    return;
  }
  queued_bytes_ += line.size();
  queue_.push_back(std::move(line));
  write_more();
}

void ClientSession::write_more()
{
  if (writing_ || queue_.empty() || closed_) {
    return;
  }
  writing_ = true;
  asio::async_write(socket_, asio::buffer(queue_.front()),
                    [self = shared_from_this()](const std::error_code& ec, std::size_t) {
                      self->writing_ = false;
                      if (ec || self->closed_) {
                        self->close();
                        self->queue_.clear();
                        return;
                      }
                      self->queued_bytes_ -= self->queue_.front().size();
                      self->queue_.pop_front();
                      self->write_more();
                    });
}

void ClientSession::close()
{
  if (closed_) {
    return;
  }
  closed_ = true;
  std::error_code ignored;
  socket_.shutdown(asio::socket_base::shutdown_both, ignored);
  socket_.close(ignored);
  if (!writing_) {
    queue_.clear();  // else the pending write still points into queue_.front(): its handler clears
  }
  queued_bytes_ = 0;
  if (on_close_) {
    auto callback = std::move(on_close_);
    callback(*this);
  }
}

RpcServer::RpcServer(asio::io_context& io, SocketOptions options, ClientSession::Handler handler)
    : io_(io), options_(std::move(options)), handler_(std::move(handler))
{
}

RpcServer::~RpcServer()
{
  stop();
}

void RpcServer::listen()
{
  namespace fs = std::filesystem;
  const auto& path = options_.path;
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  if (fs::is_socket(fs::symlink_status(path))) {
    asio::local::stream_protocol::socket probe(io_);
    probe.connect(asio::local::stream_protocol::endpoint(path.string()), ec);
    if (!ec) {
      throw std::runtime_error(fmt::format("{}: another daemon is listening there", path.string()));
    }
    fs::remove(path);
  } else if (fs::exists(fs::symlink_status(path))) {
    throw std::runtime_error(fmt::format("{}: exists and is not a socket", path.string()));
  }
  acceptor_.emplace(io_);
  const asio::local::stream_protocol::endpoint endpoint(path.string());
  acceptor_->open(endpoint.protocol());
  // Bind with a tight umask so there is no window in which the socket is world-accessible.
  const mode_t old_mask = ::umask(0177);
  acceptor_->bind(endpoint, ec);
  ::umask(old_mask);
  if (ec) {
    throw std::runtime_error(fmt::format("{}: cannot bind: {}", path.string(), ec.message()));
  }
  if (!options_.group.empty()) {
    const group* g = ::getgrnam(options_.group.c_str());
    if (g == nullptr) {
      throw std::runtime_error(
          fmt::format("{}: socket group \"{}\" does not exist", path.string(), options_.group));
    }
    if (::chown(path.c_str(), static_cast<uid_t>(-1), g->gr_gid) != 0) {
      throw std::runtime_error(fmt::format("{}: cannot give the socket to group {}: {}", path.string(),
                                           options_.group,
                                           std::error_code(errno, std::generic_category()).message()));
    }
  }
  if (::chmod(path.c_str(), static_cast<mode_t>(options_.mode)) != 0) {
    throw std::runtime_error(fmt::format("{}: chmod: {}", path.string(),
                                         std::error_code(errno, std::generic_category()).message()));
  }
  acceptor_->listen(asio::socket_base::max_listen_connections);
  accept_more();
}

void RpcServer::accept_more()
{
  acceptor_->async_accept([this](const std::error_code& ec, asio::local::stream_protocol::socket socket) {
    if (ec) {
      if (ec != asio::error::operation_aborted) {
        spdlog::warn("accept on {} failed: {}", options_.path.string(), ec.message());
      }
      if (acceptor_ && acceptor_->is_open() && ec != asio::error::operation_aborted) {
        accept_more();
      }
      return;
    }
    auto session = std::make_shared<ClientSession>(std::move(socket), handler_, options_.max_queue_bytes,
                                                   [this](ClientSession& s) {
                                                     // Every caller of close() holds its own reference
                                                     // (callbacks capture self, notify() copies the set).
                                                     sessions_.erase(s.shared_from_this());
                                                   });
    sessions_.insert(session);
    session->start();
    accept_more();
  });
}

void RpcServer::stop()
{
  if (acceptor_) {
    std::error_code ignored;
    acceptor_->close(ignored);
    acceptor_.reset();
    std::filesystem::remove(options_.path, ignored);
  }
  auto sessions = sessions_;
  for (const auto& s : sessions) {
    s->close();
  }
  sessions_.clear();
}

void RpcServer::notify(const std::string& topic, const std::string& method, const Json& params,
                       const std::string& job_id)
{
  std::string line;
  auto sessions = sessions_;  // send() may close and unregister a session
  for (const auto& s : sessions) {
    if (s->closed() || !s->topics.count(topic)) {
      continue;
    }
    if (s->job_filter && !job_id.empty() && *s->job_filter != job_id) {
      continue;
    }
    if (line.empty()) {
      line = protocol::make_notification(method, params);
    }
    s->send(line);
  }
}

}  // namespace thermoform::daemon_core
