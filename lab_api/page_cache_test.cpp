// The page cache over a real change listener on a throwaway PostgreSQL: a page is kept until
// the runs change, a page read while they changed is not kept, nothing is kept while the
// listener does not listen, and max_age and max_pages bound what is kept.
#include "lab_api/page_cache.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>

#include "lab/change_listener.hpp"
#include "lab/lab_schema.hpp"
#include "lab/pg.hpp"
#include "lab/testing/eventually.hpp"
#include "lab/testing/pg_server.hpp"

namespace fogrig::lab_api {
namespace {

using namespace std::chrono_literals;

using lab_testing::eventually;

class PageCacheTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir())
      GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql (scripts/install-deps installs them)";
    server = std::make_unique<lab_testing::PgServer>();
    pg = std::make_unique<lab::PgConnection>(server->conninfo());
    lab::migrate_lab(*pg);
    lab::LabChangeListener::Options o;
    o.heartbeat_ms = 200;
    o.io_timeout_ms = 500;
    o.retry_ms = 100;
    listener = std::make_unique<lab::LabChangeListener>(server->conninfo(), o);
    ASSERT_TRUE(listener->wait_listening(5s));
  }
  // A write to runs, and the wait until the listener has seen it.
  void change_runs() {
    const auto g = listener->generation();
    pg->exec(fmt::format("INSERT INTO runs VALUES ('rig-a', {}, 'noise', '{{}}', 'null', 'null', 'null', "
                         "'running', '2026-12-21T00:00:00.000Z', '', '', '', '', '{{}}')",
                         ++runs),
             "a run");
    ASSERT_TRUE(eventually([&] { return listener->generation() > g; }));
  }
  // A page that says how many times it was made.
  std::function<std::string()> page(int& made) {
    return [&made] { return "page " + std::to_string(++made); };
  }
  std::unique_ptr<lab_testing::PgServer> server;
  std::unique_ptr<lab::PgConnection> pg;
  std::unique_ptr<lab::LabChangeListener> listener;
  int runs = 0;
};

TEST_F(PageCacheTest, APageIsKeptUntilTheRunsChange) {
  PageCache cache(listener.get(), {});
  int a = 0, b = 0;
  EXPECT_EQ(cache.get("a", page(a)), "page 1");
  EXPECT_EQ(cache.get("a", page(a)), "page 1");
  EXPECT_EQ(cache.get("b", page(b)), "page 1");  // each key its own page
  EXPECT_EQ(cache.get("a", page(a)), "page 1");
  EXPECT_EQ(cache.stats().hits, 2u);
  EXPECT_EQ(cache.stats().misses, 2u);
  EXPECT_EQ(cache.stats().pages, 2u);
  change_runs();
  EXPECT_EQ(cache.get("a", page(a)), "page 2");
  EXPECT_EQ(cache.stats().pages, 1u);  // b's page was of the older list
  EXPECT_EQ(cache.get("a", page(a)), "page 2");
  EXPECT_EQ(cache.get("b", page(b)), "page 2");
}

TEST_F(PageCacheTest, APageReadWhileTheRunsChangedIsNotKept) {
  PageCache cache(listener.get(), {});
  int made = 0;
  const auto during = [&] {
    change_runs();  // the store may have answered before or after it
    return "page " + std::to_string(++made);
  };
  EXPECT_EQ(cache.get("a", during), "page 1");
  EXPECT_EQ(cache.stats().pages, 0u);
  EXPECT_EQ(cache.get("a", page(made)), "page 2");
  EXPECT_EQ(cache.get("a", page(made)), "page 2");
}

TEST_F(PageCacheTest, NothingIsKeptWhileTheListenerDoesNotListen) {
  PageCache cache(listener.get(), {});
  int made = 0;
  EXPECT_EQ(cache.get("a", page(made)), "page 1");
  server->stop();
  ASSERT_TRUE(eventually([&] { return !listener->listening(); }));
  EXPECT_EQ(cache.get("a", page(made)), "page 2");
  EXPECT_EQ(cache.get("a", page(made)), "page 3");
  EXPECT_EQ(cache.stats().hits, 0u);
  server->start();
  ASSERT_TRUE(eventually([&] { return listener->listening(); }, 10s));
  EXPECT_EQ(cache.get("a", page(made)), "page 4");  // what changed meanwhile is unknown
  EXPECT_EQ(cache.get("a", page(made)), "page 4");

  PageCache none(nullptr, {});  // no listener: never kept
  EXPECT_EQ(none.get("a", page(made)), "page 5");
  EXPECT_EQ(none.get("a", page(made)), "page 6");
}

TEST_F(PageCacheTest, MaxAgeAndMaxPagesBoundWhatIsKept) {
  PageCache young(listener.get(), {.max_pages = 2, .max_age = 200ms});
  int a = 0, b = 0, c = 0;
  EXPECT_EQ(young.get("a", page(a)), "page 1");
  EXPECT_EQ(young.get("a", page(a)), "page 1");
  std::this_thread::sleep_for(250ms);
  EXPECT_EQ(young.get("a", page(a)), "page 2");  // older than max_age: read again
  EXPECT_EQ(young.get("b", page(b)), "page 1");
  EXPECT_EQ(young.stats().pages, 2u);
  EXPECT_EQ(young.get("c", page(c)), "page 1");  // a third page: the others dropped
  EXPECT_EQ(young.stats().pages, 1u);
  EXPECT_EQ(young.get("c", page(c)), "page 1");

  int thrown = 0;
  EXPECT_THROW(young.get("d",
                         [&]() -> std::string {
                           ++thrown;
                           throw std::runtime_error("the store failed");
                         }),
               std::runtime_error);
  EXPECT_THROW(young.get("d",
                         [&]() -> std::string {
                           ++thrown;
                           throw std::runtime_error("the store failed");
                         }),
               std::runtime_error);
  EXPECT_EQ(thrown, 2);  // an error is never kept
}

}  // namespace
}  // namespace fogrig::lab_api
